# mcexp first: it chooses the offscreen GL backend before MuJoCo is imported and pins NumPy's
# and OpenBLAS's kernels before NumPy loads (mcexp.kernels), in this process and the ones it starts
import mcexp  # noqa: F401

# isort: split
import contextlib
import importlib.util
import io
import logging
import multiprocessing
import os
import shlex
import subprocess
import sys
import traceback
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from unittest import mock

import numpy as np
import pytest
import yaml
from filelock import FileLock

ROOT = Path(__file__).resolve().parents[1]
TINY = [
    "optimizer.popsize=3",
    "budget.updates=2",
    "method.scenarios=2",
    "policy.duration=0.3",
    "policy.n_basis=2",
    "eval.trials=2",
]
EXPERIMENTS = (
    "pih",
    "mmpih",
    "pih_paper",
    "mmpih_paper",
    "pih_dr",
    "mmpih_dr",
    "pih_entrance",
    "mmpih_entrance",
    "friction",
    "stability",
    "pih_uncalibrated",
    "mmpih_uncalibrated",
    "pih_baselines",
    "mmpih_baselines",
    "pih_rl",
    "mmpih_rl",
    "pih_rl_proxy",
    "mmpih_rl_proxy",
    "pih_rl_paper",
    "mmpih_rl_paper",
    "pih_rl_x10",
    "mmpih_rl_x10",
    "pih_rl_held",
    "mmpih_rl_held",
)
RL_SWEEPS = tuple(s for s in EXPERIMENTS if "_rl" in s)
"""The PPO sweeps of :data:`EXPERIMENTS` (``*_rl``, ``*_rl_proxy``, ``*_rl_paper``,
``*_rl_x10``, ``*_rl_held``), read by the baselines stage (and all but ``*_rl_paper`` by
validation)."""
HAS_RL = importlib.util.find_spec("stable_baselines3") is not None
"""Whether the rl extra is installed (``make install RL=1``): the tiny pipeline's PPO stages
run only then (``make test`` without it leaves PPO out of the tiny results; CI installs it)."""
HAS_DRAKE = importlib.util.find_spec("pydrake") is not None
"""Whether the drake extra is installed (``make install DRAKE=1``): the tiny pipeline's Drake
stage runs only then (CI installs it)."""
NO_MUJOCO = "import sys; sys.modules['mujoco'] = None; sys.modules['dm_control'] = None; "
"""Python that makes MuJoCo and dm_control unimportable in a fresh interpreter."""


@pytest.fixture
def rng():
    return np.random.default_rng(12345)


def random_layout(rng, n_contacts, kind):
    """Random body-frame contact points and a stiffness of the given kind."""
    points = rng.uniform(-0.06, 0.06, size=(n_contacts, 2))
    if kind == "scalar":
        k = 800.0
    elif kind == "per_contact":
        k = rng.uniform(200.0, 2000.0, size=n_contacts)
    else:
        a = rng.normal(size=(n_contacts, 2, 2))
        k = 500.0 * (a @ np.swapaxes(a, -1, -2) + 0.5 * np.eye(2))
    return points, k


@contextlib.contextmanager
def _restored_logging():
    """Logging as it was, whatever a Hydra run in between configured (root handlers, their
    formatters, levels): the handlers Hydra added are closed."""
    root, ours = logging.getLogger(), logging.getLogger("mcexp")
    handlers = list(root.handlers)
    formats = [h.formatter for h in handlers]
    levels = (root.level, ours.level)
    try:
        yield
    finally:
        for handler in root.handlers:
            if handler not in handlers:
                handler.close()
        root.handlers[:] = handlers
        for handler, fmt in zip(handlers, formats, strict=True):
            handler.setFormatter(fmt)
        root.setLevel(levels[0])
        ours.setLevel(levels[1])


def mcexp_app(argv: list[str]) -> str:
    """``python -m mcexp ARGV`` in this process, with the basic launcher (every job here, one
    after another): the precheck, the sweep's callbacks, its log and the job folders as a
    subprocess makes them.  Returns what it printed and logged (Hydra's console log goes to
    stdout)."""
    from hydra.core.global_hydra import GlobalHydra

    from mcexp.experiment import app

    text = io.StringIO()
    with (
        _restored_logging(),
        mock.patch.dict(os.environ),
        mock.patch.object(sys, "argv", ["mcexp"]),
        contextlib.redirect_stdout(text),
    ):
        try:
            app.main([*argv, "hydra/launcher=basic"])
        except SystemExit as err:
            message = f"mcexp {shlex.join(argv)}: exit {err.code}\n{text.getvalue()[-3000:]}"
            raise AssertionError(message) from None
        finally:
            GlobalHydra.instance().clear()
    return text.getvalue()


def mcexp_sweep(argv: list[str], seeds: int | None = None) -> list[Path]:
    """The job folders of the sweep ``python -m mcexp ARGV`` (with ``-m``), each job composed
    once and run here by :func:`~mcexp.experiment.job.run_job`: Hydra's basic sweeper's jobs
    (the task's declared sweep crossed with the command line's), each into the folder the
    app gives it, without the app's own files (``.hydra/``, ``app.log``, ``summary.csv``).
    A third of :func:`mcexp_app`'s config compositions (test_app checks the two agree).
    ``seeds``: run only the first ``seeds`` training seeds of the sweep's ``seed`` list."""
    from hydra import compose, initialize_config_dir
    from hydra._internal.core_plugins.basic_sweeper import BasicSweeper
    from hydra.core.override_parser.overrides_parser import OverridesParser
    from omegaconf import open_dict

    from mcexp.experiment.app import CONF_DIR
    from mcexp.experiment.job import run_job

    assert "-m" in argv, argv
    words = [a for a in argv if a != "-m"]
    hydra_args = [a for a in words if a.startswith(("hydra.", "hydra/"))]
    parser = OverridesParser.create()
    task = parser.parse_overrides([a for a in words if a not in hydra_args])
    first = [
        f"{o.get_key_element()}={next(iter(o.sweep_string_iterator()))}"
        if o.is_sweep_override()
        else o.input_line
        for o in task
    ]
    folders = []
    with initialize_config_dir(config_dir=str(CONF_DIR), version_base="1.3"):
        cfg = compose("config", overrides=[*first, *hydra_args], return_hydra_config=True)
        declared = [f"{k}={v}" for k, v in (cfg.hydra.sweeper.params or {}).items()]
        overrides = parser.parse_overrides([*declared, *(o.input_line for o in task)])
        swept = [o for o in overrides if o.get_key_element() == "seed"]
        if seeds is not None and swept and swept[-1].is_sweep_override():
            first_seeds = list(swept[-1].sweep_string_iterator())[:seeds]
            overrides += parser.parse_overrides([f"seed={','.join(first_seeds)}"])
        (jobs,) = BasicSweeper.split_arguments(overrides, None)
        for job in jobs:
            cfg = compose("config", overrides=[*job, *hydra_args], return_hydra_config=True)
            folder = Path(cfg.hydra.sweep.dir) / cfg.hydra.sweep.subdir
            with open_dict(cfg):
                del cfg["hydra"]  # what the app's task function gets
            run_job(cfg, folder)
            folders.append(folder)
    return folders


def mcexp_command(argv: list[str]) -> str:
    """``mcexp ARGV`` (the console script's subcommand) in this process; returns its output."""
    from mcexp import cli

    text = io.StringIO()
    with contextlib.redirect_stdout(text):
        try:
            cli.main(argv)
        except SystemExit as err:
            if err.code:
                message = f"mcexp {shlex.join(argv)}: exit {err.code}\n{text.getvalue()[-3000:]}"
                raise AssertionError(message) from None
    return text.getvalue()


def _session_base(tmp_path_factory) -> Path:
    """This test session's temporary folder, shared by its pytest-xdist workers (a fresh
    one per session)."""
    base = tmp_path_factory.getbasetemp()
    return base.parent if os.environ.get("PYTEST_XDIST_WORKER") else base


def once_per_session(tmp_path_factory, name: str, build) -> None:
    """``build()`` once per test session: under pytest-xdist the first worker to ask runs it
    and the others wait on a file lock, then use what it made (pytest-xdist's documented
    recipe); a failure is reported to every worker that asks."""
    base = _session_base(tmp_path_factory)
    done, failed = base / f"{name}.built", base / f"{name}.failed"
    with FileLock(str(base / f"{name}.lock")):
        if failed.exists():
            pytest.fail(f"building {name} failed in another worker:\n{failed.read_text()}")
        if not done.exists():
            try:
                build()
            except BaseException:
                failed.write_text(traceback.format_exc()[-4000:])
                raise
            done.touch()


def stage_commands(stage: str, root: Path) -> list[list[str]]:
    """The commands of a dvc stage, as words, writing under ``root`` instead of the project."""
    cmd = yaml.safe_load((ROOT / "dvc.yaml").read_text())["stages"][stage]["cmd"]
    return [
        [w.replace("results/", f"{root}/results/") for w in shlex.split(line)]
        for line in ([cmd] if isinstance(cmd, str) else cmd)
    ]


SMALL = {
    "maps": ["--grid", "3"],
    "fidelity": ["--random", "1", "--trials", "2"],
    "calibration": ["--quick", "--trials", "2"],
    "sensitivity": ["--quick", "--trials", "2"],
    "terminal": ["--trials", "2"],
    # one calibration pose per row: Drake's full-length scenes are most of the stage's time
    "drake": ["--grid", "3", "--tilts", "1", "--trials", "1", "--workers", "1"],
    "exploration": ["--draws", "2"],
}
"""The tiny size of each study command of a stage (its sweeps take :data:`TINY`)."""


TINY_SEEDS = 2
"""The training seeds of each tiny sweep (the first two of a stage's three): enough for every
per-seed spread and paired test the report and the book draw, a third fewer jobs to train,
plot and read than the stage's."""


TINY_RL = [
    "rl.episodes=1",
    "rl.n_envs=2",
    "rl.n_steps=15",
    "rl.batch_size=30",
    "rl.n_epochs=1",
    "rl.curve_points=1",
]
"""The tiny size of a PPO sweep, which also runs one job only: its first row and seed."""


def _tiny_sweep(words: list[str]) -> list[str]:
    if "method=ppo" not in words:
        return [*words, *TINY]
    first = ("seed=", "task.chamfer_ratio=")
    # the job folder's name leaves out the PPO sizes, as it leaves out the task: with them a
    # proxy-world job's name runs past the file system's 255 characters
    keys = ",".join(["task", *(w.split("=")[0] for w in TINY_RL)])
    named = [f"hydra.job.config.override_dirname.exclude_keys=[{keys}]"]
    return [w.split(",")[0] if w.startswith(first) else w for w in words] + TINY + TINY_RL + named


def run_stage(stage: str, root: Path) -> None:
    """A dvc stage at a tiny size in this process: its sweeps through :func:`mcexp_sweep`
    with :data:`TINY` on :data:`TINY_SEEDS` seeds (and a PPO sweep one job with
    :data:`TINY_RL`), its study commands
    through :func:`mcexp_command` with :data:`SMALL`."""
    for words in stage_commands(stage, root):
        if words[:3] == ["python", "-m", "mcexp"]:
            mcexp_sweep(_tiny_sweep(words[3:]), seeds=TINY_SEEDS)
        else:
            assert words[0] == "mcexp", words
            if not HAS_RL:  # the PPO sweeps were not run: read without them
                words = [w for w in words if not w.endswith(RL_SWEEPS)]
            mcexp_command([*words[1:], *SMALL.get(words[1], [])])


STUDIES = ("drake", "terminal", "transfer", "fidelity", "calibration", "baselines")
STUDIES += ("convergence", "validation", "exploration", "maps")
"""The study stages of the tiny pipeline, each reading only :data:`EXPERIMENTS`' and the
``cmaes`` and ``sensitivity`` stages' sweeps (longest first, so that the pool ends together)."""


def _tiny_stage(stage: str, root: Path) -> str:
    run_stage(stage, root)
    return stage


def build_tiny_results(root: Path, workers: int = 2) -> None:
    """Every dvc stage of the paper at a tiny size but the report (and the training study):
    ``root/results``. The sweeps first, then the studies that read them, each in a pool of
    ``workers`` fresh processes, so that the suite's longest chain (these results, then the
    book) takes both cores while the other tests wait for a core instead of the chain."""
    sweeps = ("pih_rl", "pih", "pih_baselines", "sensitivity", "cmaes", *EXPERIMENTS)
    for phase in (dict.fromkeys(sweeps), STUDIES):
        stages = [
            s
            for s in phase
            if not (
                ((s.endswith(RL_SWEEPS) or s == "exploration") and not HAS_RL)
                or (s == "drake" and not HAS_DRAKE)
            )
        ]
        context = multiprocessing.get_context("spawn")  # no MuJoCo or GL state forked
        with ProcessPoolExecutor(min(workers, len(stages)), mp_context=context) as pool:
            list(pool.map(_tiny_stage, stages, [root] * len(stages)))


def build_report(results: Path) -> None:
    """The report of the tiny results' experiments into ``results/report``, run in a fresh
    interpreter with MuJoCo and dm_control made unimportable: it reads files, nothing is
    simulated again."""
    table1 = [
        s
        for s in EXPERIMENTS
        if s not in RL_SWEEPS and not s.endswith(("_uncalibrated", "_baselines", "_paper"))
    ]
    args = (
        [f"{results}/{s}" for s in table1]
        + ["--maps", f"{results}/maps", "--transfer", f"{results}/transfer"]
        + ["--calibration", f"{results}/calibration", "--uncalibrated"]
        + [f"{results}/pih_uncalibrated", f"{results}/mmpih_uncalibrated"]
        + ["--out", f"{results}/report"]
    )
    block = NO_MUJOCO + "from mcexp.cli import main; main(['report', *sys.argv[1:]])"
    proc = subprocess.run(
        [sys.executable, "-c", block, *args],
        cwd=results.parent,
        capture_output=True,
        text=True,
        timeout=900,
        check=False,
    )
    assert proc.returncode == 0, proc.stderr[-3000:]


@pytest.fixture(scope="session")
def tiny_results(tmp_path_factory):
    """``results/`` of :func:`build_tiny_results`, built once per test session."""
    root = _session_base(tmp_path_factory) / "paper"
    once_per_session(tmp_path_factory, "paper", lambda: build_tiny_results(root))
    return root / "results"


def report_once(tmp_path_factory, results: Path) -> None:
    """:func:`build_report` of ``results`` once per test session (:func:`once_per_session`)."""
    once_per_session(tmp_path_factory, "report", lambda: build_report(results))


@pytest.fixture(scope="session")
def tiny_report(tiny_results, tmp_path_factory):
    """``results/report`` of :func:`build_report`, built once per test session (beside the
    book, where the book is built too: test_book)."""
    report_once(tmp_path_factory, tiny_results)
    return tiny_results / "report"


SLOW_FIXTURES = {"tiny_results", "tiny_report", "basic_sweep", "built"}
"""Fixtures that run sweeps or the book: a test using one is ``slow``."""
FIRST, LAST = {"built"}, {"tiny_results", "tiny_report"}
"""The suite's longest chain (the tiny results, then the book) starts first; every other test
that needs the tiny results (the report's among them) comes last, when those are built, so
that no worker sits waiting on them while other tests are still queued."""


def pytest_collection_modifyitems(items):
    """Tier the suite: tests that run subprocesses or sweeps (kill-and-resume, launchers,
    the tiny pipeline, the book) are ``slow``; ``pytest -m "not slow"`` runs the fast tier and
    ``make test`` both.  Then order it for two or more workers (:data:`FIRST`, :data:`LAST`;
    pytest-xdist's worksteal mode balances the rest)."""
    for item in items:
        if SLOW_FIXTURES & set(getattr(item, "fixturenames", ())):
            item.add_marker(pytest.mark.slow)

    def rank(item):
        names = set(getattr(item, "fixturenames", ()))
        return 0 if FIRST & names else 2 if LAST & names else 1

    items.sort(key=rank)  # stable: the order within each rank stays pytest's
