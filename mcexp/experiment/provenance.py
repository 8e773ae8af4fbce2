"""What made a result: the git commit of the code and the machine it ran on.

Job folders record the commit (``metrics.json``); figures carry :func:`made_by`'s line, so a
reader of any figure knows which command, which code and what hardware made it.
"""

from __future__ import annotations

import os
import platform
import subprocess
from importlib import metadata
from pathlib import Path

__all__ = ["git_commit", "machine", "made_by", "versions"]

ROOT = Path(__file__).resolve().parents[2]


def git_commit(short: bool = False) -> str | None:
    """The checkout's ``HEAD`` (None outside a git checkout or without git)."""
    args = ["git", "-C", str(ROOT), "rev-parse", *(["--short"] if short else []), "HEAD"]
    try:
        proc = subprocess.run(args, capture_output=True, text=True, timeout=10, check=True)
    except (OSError, subprocess.SubprocessError):
        return None
    return proc.stdout.strip() or None


def machine() -> str:
    """The hardware in words, e.g. ``2-core x86_64 machine``."""
    return f"{os.cpu_count()}-core {platform.machine()} machine"


def made_by(command: str) -> str:
    """One line for a figure: ``command · commit abc1234 · 2-core x86_64 machine``."""
    return f"{command} · commit {git_commit(short=True) or 'unknown'} · {machine()}"


def versions(packages) -> dict[str, str | None]:
    """The installed version of each of ``packages`` (None where one is not installed)."""
    out = {}
    for name in packages:
        try:
            out[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            out[name] = None
    return out
