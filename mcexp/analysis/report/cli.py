"""``mcexp report SWEEP... [--maps D] [--transfer D] [--out D]``: tables.

The command line of :func:`mcexp.analysis.report.build.report`: every table and figure of the
job folders under the sweeps, and ``report.md``, written into ``--out``.
"""

from __future__ import annotations

import argparse
import shlex
import sys

from mcexp.analysis import plots
from mcexp.analysis.refusal import refuse_missing
from mcexp.analysis.report.build import report
from mcexp.experiment.jobfolder import check_out
from mcexp.experiment.provenance import made_by

__all__ = ["main", "parser"]


def parser() -> argparse.ArgumentParser:
    """The arguments of ``mcexp report``."""
    p = argparse.ArgumentParser(prog="mcexp report", description=__doc__.split("\n")[0])
    p.add_argument("paths", nargs="+", help="sweep or job folders")
    p.add_argument("--out", default="results/report")
    p.add_argument("--maps", default=None, help="folder written by mcexp maps")
    p.add_argument(
        "--transfer",
        default=None,
        metavar="DIR",
        help="folder written by mcexp transfer (trials_proxy.csv, gaps.csv)",
    )
    p.add_argument(
        "--calibration",
        default=None,
        metavar="DIR",
        help="folder written by mcexp calibration (best.json)",
    )
    p.add_argument(
        "--uncalibrated",
        nargs="+",
        default=None,
        metavar="SWEEP",
        help="sweeps of the scene before the calibration (physics=uncalibrated)",
    )
    return p


def main(argv: list[str] | None = None) -> None:
    """Parse ``argv``, check ``--out`` before any work, write the report; a bad input exits
    with status 2 and one line."""
    p = parser()
    argv = sys.argv[1:] if argv is None else list(argv)
    args = p.parse_args(argv)
    check_out("mcexp report", args.out)
    refuse_missing("mcexp report", args.paths, "a sweep or job folder")
    try:  # every figure names this command, the commit and the machine
        with plots.stamping(made_by(shlex.join(["mcexp", "report", *argv]))):
            written = report(
                args.paths, args.out, args.maps, args.transfer, args.calibration, args.uncalibrated
            )
    except ValueError as err:
        p.exit(2, f"mcexp report: error: {err}\n")
    print(", ".join(f"{k}: {v}" for k, v in written.items()) + f" -> {args.out}")


if __name__ == "__main__":
    main()
