import shlex
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml

import mcexp  # noqa: F401  (chooses the offscreen GL backend before mujoco is imported)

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
    "pih_dr",
    "mmpih_dr",
    "pih_entrance",
    "mmpih_entrance",
    "friction",
    "stability",
    "pih_uncalibrated",
    "mmpih_uncalibrated",
)
TRANSFERRED = ("pih", "mmpih", "pih_dr", "mmpih_dr", "friction")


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


def run(module, args, cwd, env=None):
    proc = subprocess.run(
        [sys.executable, "-m", module, *args],
        cwd=cwd,
        text=True,
        env=env,
        capture_output=True,
        timeout=900,
        check=False,
    )
    assert proc.returncode == 0, proc.stderr[-3000:] + proc.stdout[-3000:]
    return proc


@pytest.fixture(scope="session")
def tiny_results(tmp_path_factory):
    """Every dvc experiment stage at a tiny size, the maps and the report: ``results/``."""
    root = tmp_path_factory.mktemp("paper")
    stages = yaml.safe_load((ROOT / "dvc.yaml").read_text())["stages"]
    for stage in EXPERIMENTS:
        args = [
            a.replace("results/", f"{root}/results/") for a in shlex.split(stages[stage]["cmd"])[3:]
        ]
        run("mcexp", [*args, *TINY], root)
    run(
        "mcexp.studies.maps",
        [
            f"{root}/results/pih",
            f"{root}/results/mmpih",
            "--out",
            f"{root}/results/maps",
            "--grid",
            "3",
        ],
        root,
    )
    run(
        "mcexp.studies.fidelity",
        [f"{root}/results/pih", f"{root}/results/mmpih", "--random", "1", "--trials", "2"]
        + ["--out", f"{root}/results/fidelity"],
        root,
    )
    run(
        "mcexp.studies.transfer",
        [f"{root}/results/{s}" for s in TRANSFERRED]
        + ["--gaps", "--out", f"{root}/results/transfer"],
        root,
    )
    run(
        "mcexp.studies.calibration",
        ["--quick", "--trials", "2", "--out", f"{root}/results/calibration", "--trained"]
        + [f"{root}/results/pih", f"{root}/results/mmpih"],
        root,
    )
    table1 = [s for s in EXPERIMENTS if not s.endswith("_uncalibrated")]
    run(
        "mcexp.analysis.report.cli",
        [f"{root}/results/{s}" for s in table1]
        + ["--maps", f"{root}/results/maps", "--transfer", f"{root}/results/transfer"]
        + ["--calibration", f"{root}/results/calibration", "--uncalibrated"]
        + [f"{root}/results/pih_uncalibrated", f"{root}/results/mmpih_uncalibrated"]
        + ["--out", f"{root}/results/report"],
        root,
    )
    return root / "results"


SLOW_FIXTURES = {"tiny_results", "basic_sweep", "built"}
"""Fixtures that run subprocess sweeps or the book: a test using one is ``slow``."""


def pytest_collection_modifyitems(items):
    """Tier the suite: tests that run subprocesses (sweeps, kill-and-resume, launchers, the
    tiny pipeline, the book) are ``slow``; ``pytest -m "not slow"`` runs the fast tier and
    ``make test`` both."""
    for item in items:
        if SLOW_FIXTURES & set(getattr(item, "fixturenames", ())):
            item.add_marker(pytest.mark.slow)
