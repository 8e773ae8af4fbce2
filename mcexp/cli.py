"""``mcexp <command>``: every command of the project behind one console script.

``mcexp run ...`` is the Hydra app (the same as ``python -m mcexp ...``); every other command
reads or re-simulates finished job folders. ``mcexp <command> --help`` lists its arguments.
Every command refuses a damaged file of a job folder with exit status 2 and one line,
``mcexp <command>: error: ...``, that names the file and what is wrong with it
(:func:`mcexp.experiment.jobfolder.refusing_damage`).
"""

from __future__ import annotations

import importlib
import sys

COMMANDS: dict[str, tuple[str, str]] = {
    "run": ("mcexp.experiment.app", "train and test: the Hydra app (python -m mcexp)"),
    "report": ("mcexp.analysis.report.cli", "tables, figures and report.md of finished sweeps"),
    "compare": ("mcexp.analysis.compare", "what changed between two sweeps of the same jobs"),
    "replay": ("mcexp.experiment.replay", "re-simulate a job's trial: video and outcome check"),
    "upgrade": ("mcexp.experiment.upgrade", "older job folders in the current format"),
    "maps": ("mcexp.studies.maps", "success maps over the hole's offset"),
    "probe": ("mcexp.studies.probe", "the straight insertion on Table I's rows"),
    "calibration": ("mcexp.studies.calibration", "fit the scene's open quantities"),
    "sensitivity": ("mcexp.studies.sensitivity", "the straight insertion over the error's scale"),
    "transfer": ("mcexp.studies.transfer", "finished policies tested in the proxy world"),
    "fidelity": ("mcexp.studies.fidelity", "finished policies at coarser physics timesteps"),
    "convergence": ("mcexp.studies.convergence", "learning curves and stopping rules"),
    "baselines": ("mcexp.analysis.baselines", "every method beside the robust DMP, same trials"),
    "validation": ("mcexp.studies.validation", "success on validation poses over physics steps"),
    "exploration": ("mcexp.studies.exploration", "PPO's cost by term, exploring and not"),
    "terminal": ("mcexp.studies.terminal", "terminal costs priced on validation poses, and a rule"),
    "drake": ("mcexp.studies.crosssim", "capture law and policies in Drake beside MuJoCo"),
    "bench": ("mcexp.studies.bench", "rollout and training throughput"),
    "doctor": ("mcexp.studies.doctor", "whether this machine computes the recorded bits"),
    "repro": ("mcexp.studies.repro", "the book's pipeline (dvc.yaml), PPO's trainings opt-in"),
}


def usage() -> str:
    width = max(map(len, COMMANDS))
    lines = [f"  {name:<{width}}  {text}" for name, (_, text) in COMMANDS.items()]
    return "usage: mcexp <command> [arguments]\n\ncommands:\n" + "\n".join(lines)


def main(argv: list[str] | None = None) -> None:
    argv = sys.argv[1:] if argv is None else list(argv)
    if not argv or argv[0] in ("-h", "--help"):
        print(usage())
        return
    name, rest = argv[0], argv[1:]
    if name not in COMMANDS:
        print(
            f"mcexp: error: unknown command {name!r}; accepted: {', '.join(COMMANDS)}",
            file=sys.stderr,
        )
        sys.exit(2)
    module = importlib.import_module(COMMANDS[name][0])
    if name == "run":
        sys.argv = ["mcexp run", *rest]  # Hydra names the app after argv[0]
    from mcexp.experiment.jobfolder import refusing_damage  # imported by every command

    with refusing_damage(f"mcexp {name}"):
        module.main(rest)


if __name__ == "__main__":
    main()
