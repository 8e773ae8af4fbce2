"""``mcexp repro``: the pipeline's stages in order, PPO's trainings held unless asked for."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from mcexp.studies import repro

ROOT = Path(__file__).resolve().parents[1]
pytestmark = pytest.mark.filterwarnings("ignore::DeprecationWarning")  # DVC's own, on its trie


def test_trains_rl_reads_the_method_word_of_each_command():
    assert repro.trains_rl("python -m mcexp +task=pih method=ppo study=baselines -m")
    assert repro.trains_rl(["echo x", "python -m mcexp method=ppo"])
    assert not repro.trains_rl("python -m mcexp +task=pih -m method=robust")
    assert not repro.trains_rl("mcexp exploration results/pih_rl --method ppo")


def _overlaps(a: str, b: str) -> bool:
    """Whether two paths are the same or one lies inside the other."""
    pa, pb = Path(a).parts, Path(b).parts
    n = min(len(pa), len(pb))
    return pa[:n] == pb[:n]


def _paths(entries) -> list[str]:
    return [next(iter(e)) if isinstance(e, dict) else e for e in entries or []]


def _upstream(stages: dict, names, skip=frozenset()) -> set:
    """Every stage some of ``names`` needs, through stages outside ``skip``, by the paths of
    the YAML (an independent reading of DVC's graph)."""
    seen, todo = set(), list(names)
    while todo:
        name = todo.pop()
        if name in seen:
            continue
        seen.add(name)
        for other, spec in stages.items():
            if other in skip or other == name:
                continue
            outs = _paths(spec.get("outs"))
            if any(_overlaps(o, d) for o in outs for d in _paths(stages[name].get("deps"))):
                todo.append(other)
    return seen


def test_the_plan_of_the_projects_pipeline_holds_exactly_the_ppo_trainings():
    stages = yaml.safe_load((ROOT / "dvc.yaml").read_text())["stages"]
    ppo = {n for n, s in stages.items() if "method=ppo" in s["cmd"]}
    needed = _upstream(stages, repro.DEFAULT_TARGETS)
    run, held = repro.plan(ROOT)
    assert ppo and set(held) == ppo & needed
    assert set(run) == _upstream(stages, repro.DEFAULT_TARGETS, skip=ppo) - ppo
    assert len(run) == len(set(run)) and run[-1] in repro.DEFAULT_TARGETS
    position = {n: i for i, n in enumerate(run)}
    for name in run:  # every stage after all the stages it reads
        for other in _upstream(stages, [name], skip=ppo) - {name}:
            assert position[other] < position[name], (other, name)
    everything, none = repro.plan(ROOT, rl=True)
    assert none == [] and set(everything) == needed


def test_an_unknown_target_is_refused_in_one_line(capsys):
    with pytest.raises(SystemExit) as exit_:
        repro.main(["--root", str(ROOT), "--dry-run", "reprot"])
    assert exit_.value.code == 2
    line = capsys.readouterr().err.strip().splitlines()[-1]
    assert line.startswith("mcexp repro: error: no stage reprot in ") and "accepted: " in line


def test_a_ppo_target_without_rl_is_refused_rather_than_left_out(capsys):
    with pytest.raises(SystemExit) as exit_:
        repro.main(["--root", str(ROOT), "--dry-run", "pih_rl"])
    assert exit_.value.code == 2
    line = capsys.readouterr().err.strip().splitlines()[-1]
    assert line == "mcexp repro: error: stage pih_rl trains PPO: add --rl (make repro RL=1)"
    run, held = repro.plan(ROOT, ["pih_rl"], rl=True)
    assert run == ["pih_rl"] and held == []


def _toy_pipeline(root: Path) -> None:
    """A three-stage DVC project: ``a`` and a PPO training ``rl`` feed ``b``; each stage writes
    its output and adds its name to ``runs.txt`` (not an output: a record of what ran)."""
    subprocess.run([sys.executable, "-m", "dvc", "init", "--no-scm", "-q"], cwd=root, check=True)
    write = (
        f"{sys.executable} -c \"import sys; open(sys.argv[1] + '.txt', 'w').write(sys.argv[2]);"
        f" open('runs.txt', 'a').write(sys.argv[1])\""
    )
    stages = {
        "a": {"cmd": f"{write} a made", "outs": ["a.txt"]},
        "rl": {"cmd": f"{write} rl trained method=ppo", "deps": ["src"], "outs": ["rl.txt"]},
        "b": {"cmd": f"{write} b made", "deps": ["a.txt", "rl.txt"], "outs": ["b.txt"]},
    }
    (root / "dvc.yaml").write_text(yaml.safe_dump({"stages": stages}))
    (root / "src").write_text("code")
    (root / "rl.txt").write_text("recorded")


def _repro(root: Path, *args: str) -> str:
    """``mcexp repro --root root ARGS b``; what ran since the last call."""
    before = (root / "runs.txt").read_text() if (root / "runs.txt").exists() else ""
    with pytest.raises(SystemExit) as exit_:
        repro.main(["--root", str(root), *args, "b"])
    assert exit_.value.code == 0
    return (root / "runs.txt").read_text()[len(before) :]


@pytest.mark.slow
def test_repro_runs_every_stage_but_ppos_which_it_leaves_as_recorded(tmp_path, capsys, monkeypatch):
    monkeypatch.setenv("DVC_NO_ANALYTICS", "1")
    _toy_pipeline(tmp_path)
    assert _repro(tmp_path) == "ab"
    assert "PPO's 1 stages held" in capsys.readouterr().out
    assert (tmp_path / "a.txt").read_text() == "made" == (tmp_path / "b.txt").read_text()
    assert (tmp_path / "rl.txt").read_text() == "recorded"
    assert _repro(tmp_path) == ""  # nothing changed: nothing runs
    assert _repro(tmp_path, "--force") == "ab"  # everything but PPO, changed or not
    assert (tmp_path / "rl.txt").read_text() == "recorded"
    assert _repro(tmp_path, "--rl") == "rlb"  # PPO's stage never ran: it runs, then b
    assert (tmp_path / "rl.txt").read_text() == "trained"
