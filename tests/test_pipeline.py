"""The experiments end to end at a tiny size, the report on their results, and dvc.yaml."""

import math
import re
import shlex
import shutil
import subprocess
import sys
from pathlib import Path

import pandas as pd
import pytest
import yaml
from conftest import TINY_SEEDS

from mcexp.analysis.report.tables import PAPER_TABLE1, table1
from mcexp.analysis.report.targets import table1_targets
from mcexp.analysis.stats import wilson
from mcexp.experiment.app import precheck
from mcexp.experiment.config import STARTS, compose_config
from mcexp.experiment.jobfolder import find_jobs, read_curve, read_trials

ROOT = Path(__file__).resolve().parents[1]
STAGES = yaml.safe_load((ROOT / "dvc.yaml").read_text())["stages"]
# chamfers x methods x training seeds; the entrance tables train one seed
SWEEPS = {
    "pih": 18,
    "mmpih": 12,
    "pih_dr": 9,
    "mmpih_dr": 6,
    "pih_entrance": 6,
    "mmpih_entrance": 4,
    "friction": 12,
    "stability": 2,
    "pih_uncalibrated": 18,
    "mmpih_uncalibrated": 12,
    "pih_uncalibrated_r15": 3,  # robust on one row, 3 seeds
    "pih_baselines": 18,
    "mmpih_baselines": 12,
    "pih_rl": 9,  # (the tiny pipeline runs only the first: conftest.TINY_RL)
    "mmpih_rl": 6,
    "pih_rl_proxy": 9,
    "mmpih_rl_proxy": 6,
    "pih_rl_paper": 9,
    "mmpih_rl_paper": 6,
    "pih_rl_x10": 9,
    "mmpih_rl_x10": 6,
    "pih_rl_light": 9,
    "mmpih_rl_light": 6,
    "pih_rl_held": 9,
    "mmpih_rl_held": 6,
    "pih_rl_hold10": 9,
    "mmpih_rl_hold10": 6,
}


def stage_args(name):
    """The Hydra overrides of a dvc stage's command."""
    return shlex.split(STAGES[name]["cmd"])[3:]


@pytest.mark.parametrize(("stage", "jobs"), SWEEPS.items())
def test_every_dvc_sweep_is_a_valid_hydra_sweep(stage, jobs):
    args = stage_args(stage)
    assert f"hydra.sweep.dir=results/{stage}" in args and "-m" in args
    assert precheck(args) == jobs


def test_the_cmaes_stage_trains_the_hardware_rows_robust_seed_0():
    for cmd, task in zip(STAGES["cmaes"]["cmd"], ("pih", "mmpih"), strict=True):
        args = shlex.split(cmd)[3:]
        assert f"+task={task}" in args and f"hydra.sweep.dir=results/cmaes/{task}" in args
        assert "optimizer=cmaes" in args and "method=robust" in args and "seed=0" in args
        assert "task.chamfer_ratio=0.128" in args and precheck(args) == 1


def test_the_budget_stage_carries_every_table1_robust_job_on_to_twice_its_updates():
    """Outside the book's pipeline: the Table I sweeps' robust jobs (3 chamfers x 3 seeds on
    pih, 2 x 3 on mmpih) with twice the default budget, each paired with its recorded job."""
    sweeps, studies = STAGES["budget"]["cmd"][:2], STAGES["budget"]["cmd"][2:]
    default = compose_config(["+task=pih", "method=robust"])
    twice = 2 * default.budget.updates
    for cmd, task, jobs in zip(sweeps, ("pih", "mmpih"), (9, 6), strict=True):
        args = shlex.split(cmd)[3:]
        assert f"+task={task}" in args and f"hydra.sweep.dir=results/budget/{task}" in args
        assert {"method=robust", f"budget.updates={twice}", f"budget.patience={twice}"} <= set(args)
        cfg = compose_config([a for a in args if a != "-m" and not a.startswith("hydra.")])
        assert cfg.optimizer.popsize == default.optimizer.popsize  # the default's R
        assert precheck(args) == jobs
    for task in ("pih", "mmpih"):
        compare = f"mcexp compare results/{task} results/budget/{task}"
        assert f"{compare} --out results/budget/compare/{task}" in studies
    assert STAGES["budget"]["outs"] == [{"results/budget": {"cache": False}}]
    assert "results/budget" not in STAGES["book"]["deps"]


def test_the_samples_stage_spends_the_default_budget_in_smaller_updates():
    """Outside the book's pipeline: every Table I robust job at R + 1 rollouts per scenario
    and update times its updates = 16 x 24, the default's training rollouts, judged on the
    validation poses; its held-out trials are never Table I's (eval.seed)."""
    sweeps = [c for c in STAGES["samples"]["cmd"] if c.startswith("python -m mcexp")]
    studies = [c for c in STAGES["samples"]["cmd"] if c not in sweeps]
    options = set()
    for cmd in sweeps:
        args = dict(a.split("=", 1) for a in shlex.split(cmd)[3:] if "=" in a)
        task, out = args["+task"], args["hydra.sweep.dir"]
        option = out.removeprefix("results/samples/").removesuffix(f"/{task}")
        options.add(option)
        popsize, updates = int(args["optimizer.popsize"]), int(args["budget.updates"])
        assert (popsize + 1) * updates == 16 * 24 and args["budget.patience"] == str(updates)
        assert args["eval.seed"] != "2024" and args["method"] == "robust"
        assert option == f"popsize{popsize}_decay{args.get('optimizer.covariance_decay', 0.95)}"
        one = [a for a in shlex.split(cmd)[3:] if a != "-m" and not a.startswith("hydra.")]
        cfg = compose_config(one)  # every key the stage sets exists, with the value it sets
        assert (cfg.optimizer.popsize, cfg.budget.updates) == (popsize, updates)
        assert cfg.optimizer.covariance_decay == float(args.get("optimizer.covariance_decay", 0.95))
    # the sweep's jobs are the Table I robust jobs (the count of one; the others differ only
    # in options a job takes, which the compositions above check)
    assert precheck(shlex.split(sweeps[-2])[3:]) == 9
    # the three options and the earlier default, R = 15 in 24 updates, trained by name
    assert len(options) == 4 and len(studies) == 4 and "popsize15_decay0.95" in options
    for option in options:
        folders = f"results/samples/{option}/pih results/samples/{option}/mmpih"
        assert f"mcexp validation {folders} --method robust" in " ".join(studies)
    assert STAGES["samples"]["outs"] == [{"results/samples": {"cache": False}}]
    assert "results/samples" not in STAGES["book"]["deps"]


def test_the_start_stage_trains_the_other_start_at_the_default_budget():
    """Outside the book's pipeline: every Table I robust job, started where the default does
    not start, at the default budget, judged on the validation poses; its held-out trials are
    never Table I's (eval.seed)."""
    sweeps, studies = STAGES["start"]["cmd"][:2], STAGES["start"]["cmd"][2:]
    default = compose_config(["+task=pih"]).method.start
    folders = []
    for task, cmd in zip(("pih", "mmpih"), sweeps, strict=True):
        args = dict(a.split("=", 1) for a in shlex.split(cmd)[3:] if "=" in a)
        start = args["method.start"]
        assert start in STARTS and start != default
        assert args["+task"] == task and args["method"] == "robust"
        assert args["eval.seed"] != "2024" and "budget.updates" not in args
        assert args["hydra.sweep.dir"] == f"results/start/{start}/{task}"
        folders.append(args["hydra.sweep.dir"])
        one = [a for a in shlex.split(cmd)[3:] if a != "-m" and not a.startswith("hydra.")]
        assert compose_config(one).method.start == start
    assert precheck(shlex.split(sweeps[0])[3:]) == 9
    assert precheck(shlex.split(sweeps[1])[3:]) == 6
    (study,) = studies
    out = folders[0].removesuffix("/pih") + "/validation"
    assert study == f"mcexp validation {' '.join(folders)} --method robust --out {out}"
    assert STAGES["start"]["outs"] == [{"results/start": {"cache": False}}]
    assert "results/start" not in STAGES["book"]["deps"]


def _out(out) -> str:
    """An output's path, written plain (``results/x``) or with its options."""
    return out if isinstance(out, str) else next(iter(out))


def test_every_output_but_the_report_and_the_book_is_committed_to_git():
    """No DVC remote exists: the stages' outputs live in git (``cache: false``, and not
    ignored), but the report's figures and the book's pages, which DVC caches."""
    ignored = subprocess.run(
        ["git", "check-ignore", "--no-index", "results/pih/x.csv", "results/report/x.png"],
        cwd=ROOT,
        capture_output=True,
        text=True,
        check=False,
    ).stdout.split()
    assert ignored == ["results/report/x.png"]
    for name, stage in STAGES.items():
        (out,) = stage["outs"]
        if name in ("report", "book"):
            assert isinstance(out, str), name
        else:
            assert out == {_out(out): {"cache": False}}, name


def test_dvc_stages_cover_the_paper_and_keep_hydra_out():
    assert set(STAGES) >= {"pih", "mmpih", "friction", "stability", "maps", "report", "book"}
    text = (ROOT / "dvc.yaml").read_text()
    assert "${" not in text
    for stage in STAGES.values():
        assert all(_out(o).startswith(("results/", "book/_build")) for o in stage["outs"])
        code = [d for d in stage["deps"] if d == "mcexp" or d.startswith("mcexp/")]
        # the module each command runs lies in the code the stage depends on (the layers'
        # import contract keeps core, sim and experiment from importing analysis)
        for cmd in stage["cmd"] if isinstance(stage["cmd"], list) else [stage["cmd"]]:
            words = cmd.split()
            if words[:2] != ["python", "-m"]:
                continue
            module = words[2].split(".")
            path = "/".join(module[:2]) if len(module) > 1 else "mcexp/__main__.py"
            assert "mcexp" in code or path in code, (cmd, code)


@pytest.mark.slow
@pytest.mark.skipif(
    shutil.which("dvc", path=str(Path(sys.executable).parent)) is None,
    reason="dvc is not installed (the pipeline extra)",
)
def _dvc(*args: str) -> subprocess.CompletedProcess:
    """The venv's ``dvc ARGS`` in the checkout, its output captured."""
    bin_dir = Path(sys.executable).parent
    env = {"DVC_NO_ANALYTICS": "1", "PATH": str(bin_dir)}
    return subprocess.run(
        [str(bin_dir / "dvc"), *args],
        cwd=ROOT,
        env=env,
        text=True,
        capture_output=True,
        timeout=120,
        check=False,
    )


def test_dvc_reads_the_pipeline(tmp_path):
    proc = _dvc("dag", "--mermaid")
    assert proc.returncode == 0, proc.stderr
    for stage in STAGES:
        assert stage in proc.stdout


def test_dvc_ignores_what_python_and_jupyter_write_beside_the_sources():
    """The stages hash mcexp/, conf/ and notebooks/ whole: a bytecode cache (Python writes
    one wherever PYTHONDONTWRITEBYTECODE is unset) or a JupyterLab checkpoint must not mark
    every stage changed, and the sources themselves must still count."""
    written = [
        "mcexp/analysis/__pycache__/samples.cpython-311.pyc",
        "mcexp/__pycache__/cli.cpython-311.opt-1.pyc",
        "notebooks/.ipynb_checkpoints/13_terminal-checkpoint.md",
    ]
    sources = ["mcexp/analysis/samples.py", "conf/config.yaml", "notebooks/13_terminal.md"]
    proc = _dvc("check-ignore", *written, *sources)
    assert proc.stdout.split() == written, proc.stdout + proc.stderr


def test_wilson_bounds_solve_the_score_equation():
    z = 1.959963984540054
    for k, n in [(0, 20), (6, 20), (17, 20), (20, 20), (3, 7)]:
        lo, hi = wilson(k, n)
        p = k / n
        for bound in (lo, hi):
            if 0 < bound < 1:
                assert (p - bound) ** 2 == pytest.approx(z * z * bound * (1 - bound) / n)
        assert 0 <= lo <= p <= hi <= 1
    assert wilson(0, 20)[0] == 0 and wilson(20, 20)[1] == 1
    assert all(math.isnan(b) for b in wilson(0, 0))


def synthetic_rows(successes):
    """Job rows for the paper's Table I rows; ``successes(i, method)`` of 20 each."""
    return [
        {
            "study": "table1",
            "frame": "target",
            "seed": 0,
            "task": task,
            "chamfer_ratio": ratio,
            "method": method,
            "success": successes(i, method),
            "trials": 20,
            "wall_s": 1.0,
        }
        for i, (task, ratio) in enumerate(PAPER_TABLE1)
        for method in ("base", "robust")
    ]


def test_table1_pairs_methods_and_puts_the_paper_beside():
    table = table1(pd.DataFrame(synthetic_rows(lambda i, m: 5 if m == "base" else 19)))
    assert list(zip(table["task"], table["chamfer_ratio"], strict=True)) == list(PAPER_TABLE1)
    assert (table["base"] == "5/20").all() and (table["robust"] == "19/20").all()
    assert table.loc[0, "paper_base"] == "12/20" and table.loc[4, "paper_robust"] == "16/20"
    assert table.loc[0, "robust_lo"] == pytest.approx(wilson(19, 20)[0])


def _jobs(results: Path, sweep: str) -> int:
    """How many jobs of the sweep folder ``results/sweep`` wrote their results."""
    return len(find_jobs([results / sweep]))


def test_tiny_paper_writes_every_table(tiny_results, tiny_report):
    report = tiny_report
    t1 = pd.read_csv(report / "table1.csv")
    assert len(t1) == 5 and set(t1["task"]) == {"pih", "mmpih"}
    assert {"base", "robust", "base_lo", "robust_hi", "paper_base", "paper_robust"} <= set(t1)
    assert "Robust DMP (paper)" in (report / "table1.md").read_text()
    assert "\\begin{tabular}" in (report / "table1.tex").read_text()
    entrance = pd.read_csv(report / "table1_entrance.csv")
    assert len(entrance) == 5 and (entrance["frame"] == "entrance").all()
    assert (entrance["robust_n_seeds"] == 1).all()
    assert (t1["robust_n_seeds"] == TINY_SEEDS).all()  # every seed the tiny sweeps ran
    friction = pd.read_csv(report / "friction.csv")
    assert list(friction["policy"]) == ["DMP_0.05", "DMP_0.6"] and friction.shape == (2, 3)
    stability = pd.read_csv(report / "stability.csv")
    assert list(stability["policy"]) == ["DMP_st", "DMP_unst"]
    # each policy's crossed fraction is the mean over its own trials' (an independent read)
    alpha4 = {
        float(yaml.safe_load((j / "config.yaml").read_text())["cost"]["alpha"][3]): j
        for j in (p.parent for p in (tiny_results / "stability").glob("*/metrics.json"))
    }
    assert sorted(alpha4) == sorted(stability["alpha4"])
    for _, row in stability.iterrows():
        trials = pd.read_csv(alpha4[float(row["alpha4"])] / "trials.csv")
        assert row["crossed_fraction"] == pytest.approx(trials["crossed_fraction"].mean())
    text = (report / "report.md").read_text()
    assert "## Table I" in text and "elapsed (min)" in text
    maps_row = next(line for line in text.splitlines() if line.startswith("| maps |"))
    # the maps stage read every job of the two Table I sweeps (the tiny ones: two seeds of three)
    jobs = _jobs(tiny_results, "pih") + _jobs(tiny_results, "mmpih")
    assert jobs == (SWEEPS["pih"] + SWEEPS["mmpih"]) * TINY_SEEDS // 3
    assert maps_row.startswith(f"| maps | {jobs} |")


def test_the_literal_costs_sweeps_are_rows_of_the_baselines_table(tiny_results):
    """The baselines stage reads the literal cost's sweeps: ``robust (paper Φ)`` on every
    Table I row and (with the rl extra) ``ppo ×1 (paper Φ)`` on its job's row, each with the
    successes its job folders' trials.csv record and every job's config naming the pose
    terminal."""
    from conftest import HAS_RL

    table = pd.read_csv(tiny_results / "baselines" / "baselines.csv")
    sweeps = {"robust (paper Φ)": ["pih_paper", "mmpih_paper"]}
    if HAS_RL:
        sweeps["ppo ×1 (paper Φ)"] = ["pih_rl_paper", "mmpih_rl_paper"]
    for method, names in sweeps.items():
        counted = {}
        for job in (j.parent for n in names for j in (tiny_results / n).glob("*/metrics.json")):
            config = yaml.safe_load((job / "config.yaml").read_text())
            assert config["cost"]["terminal"] == "pose", job
            key = (config["task"]["name"], round(config["task"]["chamfer_ratio"], 3))
            successes = int(pd.read_csv(job / "trials.csv")["success"].sum())
            counted[key] = counted.get(key, 0) + successes
        rows = table[table["method"] == method]
        assert counted and len(rows) == len(counted), method
        for _, row in rows.iterrows():
            assert row["success"] == counted[(row["task"], round(row["chamfer_ratio"], 3))]


@pytest.mark.parametrize("task", ["pih", "mmpih"])
def test_the_ten_times_sweep_is_the_ppo_x10_row_of_the_baselines_table(tiny_results, task):
    """``<task>_rl_x10``'s job trains on ten times the physics steps of ``<task>_rl``'s (the
    same tiny sizes), the baselines table gives it as ``ppo ×10`` on its task's row with its
    trials' successes, and the validation stage draws its curve as ``ppo ×10``."""
    from conftest import HAS_RL

    if not HAS_RL:
        pytest.skip("the rl extra is not installed (make install RL=1)")
    table = pd.read_csv(tiny_results / "baselines" / "baselines.csv")
    curves = pd.read_csv(tiny_results / "validation" / "validation.csv")
    trained = {}
    for name in (f"{task}_rl", f"{task}_rl_x10"):
        (job,) = (j.parent for j in (tiny_results / name).glob("*/metrics.json"))
        trained[name] = read_curve(job)["physics_steps"].iloc[-1]
        config = yaml.safe_load((job / "config.yaml").read_text())
        budget, chamfer = config["rl"]["budget"], config["task"]["chamfer_ratio"]
        assert config["task"]["name"] == task, config["task"]
        rows = table[(table["method"] == f"ppo ×{float(budget):g}") & (table["task"] == task)]
        row = rows[(rows["chamfer_ratio"] - chamfer).abs() < 1e-9]
        assert len(row) == 1, (name, rows)
        assert row["success"].item() == read_trials(job)["success"].sum()
        # the validation stage draws the same job's curve, as its curve.csv recorded it
        drawn = curves[curves["job"] == f"{name}/{job.name}"]
        assert set(drawn["curve"]) == {f"ppo ×{float(budget):g}"}, (name, drawn)
        assert list(drawn["validation_success"]) == list(read_curve(job)["validation_success"])
    assert trained[f"{task}_rl_x10"] == 10 * trained[f"{task}_rl"] > 0


def test_the_exploration_stage_replays_every_ppo_job_on_its_validation_poses(tiny_results):
    """``mcexp exploration`` reads the PPO sweeps' jobs, each on its seed's 20 validation
    poses: with the mean action its successes are those the job's own last curve point
    measured while it trained (stable-baselines3's predict there, the saved policy in NumPy
    here), and it explores ``--draws`` episodes a pose."""
    from conftest import HAS_RL

    if not HAS_RL:
        pytest.skip("the rl extra is not installed (make install RL=1)")
    summary = pd.read_csv(tiny_results / "exploration" / "summary.csv")
    episodes = pd.read_csv(tiny_results / "exploration" / "episodes.csv")
    from mcexp.notebook import EXPLORATION

    jobs = {
        f"{name}/{job.name}": job
        for name in EXPLORATION
        for job in find_jobs([tiny_results / name])
    }
    # the tiny pipeline trains one job a PPO sweep
    assert set(summary["job"]) == set(jobs) and len(jobs) == len(EXPLORATION) == 4
    for key, job in jobs.items():
        mine = episodes[episodes["job"] == key]
        mean, exploring = mine[mine["mode"] == "mean"], mine[mine["mode"] == "exploring"]
        assert len(mean) == 20 and len(exploring) == 2 * 20
        assert mean["success"].mean() == read_curve(job)["validation_success"].iloc[-1], key
        assert (mean["exploration_std"] == 0).all() and (exploring["exploration_std"] > 0).all()
    assert (tiny_results / "exploration" / "exploration.png").exists()


def test_tiny_paper_draws_every_figure(tiny_results, tiny_report):
    figs = tiny_report / "figures"
    for name in (
        "friction_region",
        "friction_squeeze",
        "friction_trajectories",
        "stability_squeeze",
        "stability_trajectories",
        "trials_pih_0.128",
        "map_pih_0.128",
        "map_mmpih_0.192",
    ):
        for suffix in (".png", ".svg"):
            assert (figs / f"{name}{suffix}").stat().st_size > 1000, name
    # a learning curve per job of the sweeps the report reads (the uncalibrated ones it reads
    # for their strategy alone; the baselines are the baselines table's; the R = 15 diagnostic
    # is make study's, outside the pipeline; the light PPO setting's and the hold ablation's
    # sweeps are read by mcexp compare alone, outside the pipeline too)
    from conftest import RL_SWEEPS

    unread = ("_uncalibrated", "_uncalibrated_r15", "_baselines", "_rl_light", "_rl_hold10")
    read = [s for s in SWEEPS if s not in RL_SWEEPS and not s.endswith(unread)]
    assert all(_jobs(tiny_results, s) for s in read), read
    reported = sum(_jobs(tiny_results, s) for s in read)
    assert len(list((figs / "curves").glob("*.png"))) == reported
    table1_jobs = _jobs(tiny_results, "pih") + _jobs(tiny_results, "mmpih")
    assert len(list((tiny_results / "maps").glob("*.csv"))) == table1_jobs


def test_targets_are_judged_from_the_table():
    rows = synthetic_rows(lambda i, m: 15 - 3 * (i % 3) if m == "base" else 18)
    text = "\n".join(table1_targets(table1(pd.DataFrame(rows))))
    assert "- met: robust median over seeds >= 16/20" in text
    # no trials.csv to pair: the McNemar test cannot be met
    assert "- NOT met: robust > base" in text and "p = n/a" in text
    assert "each task: yes" in text
    rows[0]["success"] = 2  # pih 0.385 base now below pih 0.256 base
    text = "\n".join(table1_targets(table1(pd.DataFrame(rows))))
    assert "each task: no" in text and "pih no" in text
    rows[1]["success"] = 15  # pih 0.385 robust below 16/20
    text = "\n".join(table1_targets(table1(pd.DataFrame(rows))))
    assert "- NOT met: robust median over seeds >= 16/20" in text


def test_the_book_stage_depends_on_exactly_the_results_its_notebooks_read():
    """Every results folder a notebook reads (through the notebook helpers) is a dependency
    of the book stage, and the stage depends on no other (results/training and results/budget
    are read only where present: those studies stay outside the book's pipeline)."""
    from mcexp.notebook import EXPLORATION, TERMINAL, TRANSFERRED

    read = set()
    for page in (ROOT / "notebooks").glob("*.md"):
        text = page.read_text()
        read |= {f"results/{s}" for s in re.findall(r'sweep\("([a-z_]+)"\)', text)}
        if "transferred()" in text:
            read |= {"results/transfer", *(f"results/{s}" for s in TRANSFERRED)}
        if "success_maps(" in text:
            read.add("results/maps")
        if "sensitivity_results()" in text:
            read.add("results/sensitivity")
        if "calibration_results()" in text:
            read.add("results/calibration")
        if "fidelity()" in text:
            read.add("results/fidelity")
        if "convergence()" in text:
            read.add("results/convergence")
        if "baselines()" in text:
            read.add("results/baselines")
        if "validation()" in text:
            read.add("results/validation")
        if "terminal_study()" in text:
            read |= {"results/terminal", *(f"results/{s}" for s in TERMINAL)}
        if "drake_results()" in text:
            read.add("results/drake")
        if "exploration()" in text:
            read |= {"results/exploration", *(f"results/{s}" for s in EXPLORATION)}
        optional = set(re.findall(r'results_dir\(\) / "([a-z_]+)"', text))
        assert optional <= {"training", "budget", "samples", "start"}, optional
    deps = {d for d in STAGES["book"]["deps"] if d.startswith("results/")}
    assert deps == read


def test_the_report_reads_files_and_needs_no_mujoco(tiny_results, tiny_report):
    """The tiny results' report was built in a fresh interpreter with MuJoCo and dm_control
    made unimportable (conftest.build_report): every figure comes from the job folders
    (nominal.npz, trials, maps), nothing is simulated again."""
    assert all(
        (job.parent / "nominal.npz").exists()
        for job in (tiny_results / "friction").glob("*/metrics.json")
    )
    figures = tiny_report / "figures"
    assert (figures / "friction_squeeze.png").exists()
    assert (figures / "stability_trajectories.png").exists()
