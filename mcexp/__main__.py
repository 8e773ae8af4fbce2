"""``python -m mcexp``: the main job.

The Hydra app (configs, sweeps, launchers) is not built yet; until it is, this entry point says
so and exits with status 2 instead of pretending to run.
"""

from __future__ import annotations

import sys


def main(argv: list[str] | None = None) -> int:
    args = sys.argv[1:] if argv is None else argv
    print(
        "mcexp: the main job (python -m mcexp +task=mmpih -m) comes with the Hydra app, "
        f"which is not built yet; nothing was run (arguments: {' '.join(args) or 'none'})",
        file=sys.stderr,
    )
    return 2


if __name__ == "__main__":
    sys.exit(main())
