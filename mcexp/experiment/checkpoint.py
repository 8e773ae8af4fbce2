"""Atomic JSON/NPZ files and optimiser checkpoints (the I/O edge of :mod:`mcexp.core.optim`).

A checkpoint is two files, ``<stem>.json`` (settings, the random generator's state) and
``<stem>.npz`` (arrays, loaded with ``allow_pickle=False``).  Each is written to a temporary
file in the same folder and renamed into place, so a reader never sees a half-written file.
"""

from __future__ import annotations

import io
import json
import os
import tempfile
import zipfile
from pathlib import Path

import numpy as np

from mcexp.core import optim

__all__ = [
    "CheckpointError",
    "atomic_write_bytes",
    "load_json",
    "load_npz",
    "load_optimizer",
    "save_json",
    "save_npz",
    "save_optimizer",
]


class CheckpointError(ValueError):
    """A checkpoint or result file is missing, partial or corrupt."""


def _file_mode() -> int:
    """The mode a plain ``open()`` would give a new file: ``0o666`` less the umask."""
    mask = os.umask(0)
    os.umask(mask)
    return 0o666 & ~mask


def atomic_write_bytes(path: str | os.PathLike, data: bytes) -> None:
    """Write ``data`` to ``path`` through a temporary file and an atomic rename.

    The file gets the mode the umask gives a new file (``mkstemp``'s 0600 would hide results
    from a colleague on a shared file system)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        os.fchmod(fd, _file_mode())
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def save_json(path: str | os.PathLike, obj) -> None:
    """Atomically write ``obj`` as indented JSON."""
    atomic_write_bytes(path, (json.dumps(obj, indent=2, sort_keys=True) + "\n").encode())


def save_npz(path: str | os.PathLike, arrays: dict[str, np.ndarray]) -> None:
    """Atomically write ``arrays`` as an uncompressed NPZ file (no object arrays)."""
    buf = io.BytesIO()
    np.savez(buf, **{k: np.asarray(v) for k, v in arrays.items()})
    atomic_write_bytes(path, buf.getvalue())


def load_json(path: str | os.PathLike):
    """Read JSON, raising :class:`CheckpointError` for a missing or corrupt file."""
    try:
        return json.loads(Path(path).read_text())
    except (OSError, json.JSONDecodeError, UnicodeDecodeError) as err:
        raise CheckpointError(f"cannot read JSON file {path}: {err}") from err


def load_npz(path: str | os.PathLike) -> dict[str, np.ndarray]:
    """Read an NPZ file with ``allow_pickle=False``; :class:`CheckpointError` if unreadable."""
    try:
        with np.load(path, allow_pickle=False) as data:
            return {k: data[k] for k in data.files}
    except (OSError, ValueError, EOFError, zipfile.BadZipFile) as err:
        raise CheckpointError(f"cannot read NPZ file {path}: {err}") from err


def save_optimizer(
    stem: str | os.PathLike, opt, rng: np.random.Generator | None = None, extra: dict | None = None
) -> None:
    """Checkpoint ``opt`` (and optionally the generator ``rng`` and JSON-able ``extra``).

    The NPZ file is written first and the JSON file last, so a JSON file present means the
    checkpoint is complete.
    """
    meta, arrays = opt.get_state()
    stem = Path(stem)
    save_npz(stem.with_suffix(".npz"), arrays)
    save_json(
        stem.with_suffix(".json"),
        {
            "optimizer": meta,
            "rng": None if rng is None else rng.bit_generator.state,
            "extra": extra or {},
        },
    )


def load_optimizer(stem: str | os.PathLike):
    """Restore ``(opt, rng, extra)`` saved by :func:`save_optimizer` (``rng`` may be None)."""
    stem = Path(stem)
    doc = load_json(stem.with_suffix(".json"))
    arrays = load_npz(stem.with_suffix(".npz"))
    try:
        opt = optim.from_state(doc["optimizer"], arrays)
        rng = None
        if doc.get("rng") is not None:
            bitgen = getattr(np.random, doc["rng"]["bit_generator"])()
            bitgen.state = doc["rng"]
            rng = np.random.Generator(bitgen)
    except (KeyError, TypeError, ValueError, AttributeError) as err:
        raise CheckpointError(f"checkpoint {stem} is inconsistent: {err}") from err
    return opt, rng, doc.get("extra", {})
