"""``mcexp repro``: reproduce the book's pipeline (``dvc.yaml``), PPO's trainings opt-in.

``mcexp repro [--rl] [--dry-run] [TARGET ...]`` (targets ``report book`` by default, as
``make repro`` calls it). Training PPO is nearly all of the pipeline's time: its stages (the
ones whose command trains ``method=ppo``: 1×, the proxy world, the paper's cost and 10× the
budget, 75 jobs) took about 26 h of the 2-core VM, every other stage about 90 min. So by
default every stage upstream of the targets *except* those is reproduced, each alone
(``dvc repro --single-item``: run when its command, dependencies or outputs changed, skipped
otherwise) in the pipeline's order, and PPO's recorded results are read as they are: the
stages that read them (the baselines table, the validation curves, PPO's exploration) run
again on them. The held stages are named on the command's first line; one whose inputs
changed is left stale, and ``dvc status`` names it: its recorded results predate the code.
``--rl`` reproduces them too (plain ``dvc repro`` of the targets). ``--force`` runs every
planned stage whether or not it changed (``dvc repro --force``): the pipeline's length from
nothing, and a check that the code still makes the recorded results.
"""

from __future__ import annotations

import argparse
import shlex
import subprocess
import sys
from pathlib import Path

__all__ = ["DEFAULT_TARGETS", "plan", "trains_rl"]

DEFAULT_TARGETS = ("report", "book")
"""What ``make repro`` reproduces: the report and the book, and everything they read."""


def trains_rl(cmd: str | list[str]) -> bool:
    """Whether a stage's command (or any of its commands) trains the reinforcement-learning
    baseline: a Hydra run with ``method=ppo``."""
    cmds = [cmd] if isinstance(cmd, str) else list(cmd)
    return any("method=ppo" in shlex.split(c) for c in cmds)


def _graph(root: Path):
    """The pipeline's stages as DVC builds them: a graph whose edges run from a stage to the
    stages whose outputs it depends on, and the stages by name."""
    from dvc.repo import Repo

    with Repo(str(root)) as repo:
        graph = repo.index.graph
        stages = {_name(s): s for s in graph.nodes if _name(s)}
    return graph, stages


def plan(root: str | Path, targets=DEFAULT_TARGETS, rl: bool = False) -> tuple[list, list]:
    """``(run, held)``: the stages to reproduce one by one, every dependency before what
    depends on it (ties by name), and the PPO stages held back (empty with ``rl``). A stage
    needed only through a held one is held with it."""
    import networkx as nx

    graph, stages = _graph(Path(root))
    missing = [t for t in targets if t not in stages]
    if missing:
        raise ValueError(
            f"no stage {', '.join(missing)} in {Path(root) / 'dvc.yaml'}; "
            f"accepted: {', '.join(sorted(stages))}"
        )
    needed = _upstream(graph, [stages[t] for t in targets])
    held = set() if rl else {s for s in needed if s.cmd and trains_rl(s.cmd)}
    asked = sorted(t for t in targets if stages[t] in held)
    if asked:
        raise ValueError(f"stage {', '.join(asked)} trains PPO: add --rl (make repro RL=1)")
    kept = graph.subgraph(needed - held)
    reach = _upstream(kept, [stages[t] for t in targets])
    order = nx.lexicographical_topological_sort(kept.subgraph(reach).reverse(), key=_name)
    return [_name(s) for s in order], sorted(_name(s) for s in needed - reach)


def _upstream(graph, nodes) -> set:
    """``nodes`` and every stage they need, in ``graph`` (its edges run to what a stage reads)."""
    import networkx as nx

    return set(nodes).union(*(nx.descendants(graph, n) for n in nodes))


def _name(stage) -> str | None:
    """A ``dvc.yaml`` stage's name (``None`` for a ``.dvc`` file's stage)."""
    return getattr(stage, "name", None)


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(prog="mcexp repro", description=__doc__.splitlines()[0])
    parser.add_argument("targets", nargs="*", default=list(DEFAULT_TARGETS), metavar="TARGET")
    parser.add_argument("--rl", action="store_true", help="reproduce PPO's trainings too")
    parser.add_argument("--force", action="store_true", help="run every stage, changed or not")
    parser.add_argument("--dry-run", action="store_true", help="print the plan, run nothing")
    parser.add_argument("--root", default=".", help="the repository (dvc.yaml's folder)")
    args = parser.parse_args(argv)
    try:
        run, held = plan(args.root, args.targets, args.rl)
    except ValueError as e:
        parser.error(str(e))
    if held:
        print(
            f"mcexp repro: PPO's {len(held)} stages held (their recorded results are read; "
            f"add --rl, or make repro RL=1, to train them): {' '.join(held)}"
        )
    force = ["--force"] if args.force else []
    cmd = [sys.executable, "-m", "dvc", "repro", *force, *(["-s", *run] if held else args.targets)]
    print("mcexp repro:", shlex.join(["dvc", *cmd[3:]]), flush=True)
    if not args.dry_run:
        sys.exit(subprocess.run(cmd, cwd=args.root).returncode)
