"""How a command that reads folders refuses bad input: one line on stderr, ``<prog>: error:
<what>``, and exit status 2, before any work (``mcexp report``, ``compare``, ``baselines`` and
the studies of :mod:`mcexp.studies`)."""

from __future__ import annotations

import sys
from collections.abc import Iterable
from pathlib import Path
from typing import NoReturn

__all__ = ["refuse", "refuse_missing"]


def refuse(prog: str, what: str) -> NoReturn:
    """Print ``<prog>: error: <what>`` on stderr and exit with status 2."""
    print(f"{prog}: error: {what}", file=sys.stderr)
    sys.exit(2)


def refuse_missing(prog: str, paths: Iterable[str | Path], what: str = "") -> None:
    """:func:`refuse` the first of ``paths`` that is not a folder: ``no such folder: <path>``,
    then ``what`` in parentheses where given (what the folder should hold)."""
    for path in paths:
        if not Path(path).is_dir():
            refuse(prog, f"no such folder: {path}" + (f" ({what})" if what else ""))
