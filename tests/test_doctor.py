"""``mcexp doctor``: the install against the lock, the processor's level and the kernels, and
the start of committed jobs trained again (``--train``)."""

import csv
import importlib.util
import json
import os
import shutil
import subprocess
import sys
from importlib import metadata
from pathlib import Path

import numpy as np
import pytest
from conftest import TINY

import mcexp
from mcexp.cli import main as mcexp_main
from mcexp.experiment.config import compose_config
from mcexp.experiment.job import run_job
from mcexp.experiment.jobfolder import read_curve
from mcexp.studies.doctor import X86_V3, X86_V4, against_lock, read_lock, retrain, x86_level

ROOT = Path(mcexp.__file__).resolve().parents[1]


def _doctor(capsys, *args):
    """``mcexp doctor ARGS`` in process: its exit status, its text and its JSON line."""
    with pytest.raises(SystemExit) as exit_:
        mcexp_main(["doctor", *args])
    out = capsys.readouterr()
    lines = out.out.strip().splitlines()
    return exit_.value.code, out, (json.loads(lines[-1]) if lines else None)


def test_the_level_is_the_psabis_from_the_flags():
    assert x86_level(X86_V4 | {"sse4_2", "avx512_vnni"}) == "v4"
    for subset in X86_V4 - X86_V3:  # any one AVX-512 subset missing: v3
        assert x86_level(X86_V4 - {subset}) == "v3"
    for flag in X86_V3:  # any one of v3's missing: below it
        assert x86_level(X86_V3 - {flag}) == "v2 or lower"
    assert x86_level(set()) is None  # not x86-64, or no /proc/cpuinfo


@pytest.mark.skipif(not mcexp._numpy_names_x86_v3(), reason="NumPy before 2.4 names no X86_V*")
def test_the_level_agrees_with_numpys_own_detection():
    """NumPy's dispatcher detects the same levels by itself (its processor's own kernels,
    which the pin would hide)."""
    block = (
        "import json, mcexp; from mcexp.studies.doctor import x86_level\n"
        "from numpy._core._multiarray_umath import __cpu_features__ as f\n"
        "print(json.dumps([x86_level(mcexp._cpu_flags()), f.get('X86_V4'), f.get('X86_V3')]))"
    )
    env = {k: v for k, v in os.environ.items() if k not in ("NPY_DISABLE_CPU_FEATURES",)}
    env["MCEXP_NATIVE_KERNELS"] = "1"
    proc = subprocess.run(
        [sys.executable, "-c", block], env=env, capture_output=True, text=True, check=True
    )
    level, v4, v3 = json.loads(proc.stdout)
    if level is None:
        pytest.skip("not an x86-64 processor")
    assert (level == "v4") == bool(v4)
    assert (level in ("v3", "v4")) == bool(v3)


def _lock(tmp_path, text):
    path = tmp_path / "requirements.lock"
    path.write_text(text)
    return path


def test_packages_off_their_pins_are_named_with_both_versions(tmp_path, capsys):
    yaml_version = metadata.version("PyYAML")
    lock = _lock(
        tmp_path,
        "# made by hand\n"
        "numpy==0.0.1             # via everything\n"
        f"pyyaml=={yaml_version}  # PEP 503 names: PyYAML installed, pyyaml pinned\n"
        "no-such-package-mcexp==1.0\n",
    )
    assert read_lock(lock) == {
        "numpy": "0.0.1",
        "pyyaml": yaml_version,
        "no-such-package-mcexp": "1.0",
    }
    installed = {"numpy": np.__version__, "pyyaml": yaml_version, "pip": "1"}
    assert against_lock(read_lock(lock), installed) == {
        "at_pin": 1,
        "off": {"numpy": [np.__version__, "0.0.1"]},
        "absent": 1,
    }
    status, out, result = _doctor(capsys, "--lock", str(lock))
    assert status == 1 and result["ok"] is False
    assert result["packages"] == {
        "at_pin": 1,
        "off": {"numpy": [np.__version__, "0.0.1"]},
        "absent": 1,
    }
    assert f"  numpy {np.__version__} (the lock pins 0.0.1)" in out.out
    assert "verdict: bits may differ" in out.out


@pytest.mark.skipif(not mcexp.kernels()["pinned"], reason="this test process is not pinned")
def test_the_checkouts_install_is_at_the_locks_pins(capsys):
    """The suite's environment is the one ``make`` installs from requirements.lock, with the
    kernels pinned (conftest imports mcexp first): the doctor finds nothing to change."""
    status, out, result = _doctor(capsys)
    assert result["lock"] == str(ROOT / "requirements.lock")
    assert result["packages"]["off"] == {} and result["packages"]["at_pin"] > 50
    pins = read_lock(Path(result["lock"]))
    assert result["packages"]["at_pin"] + result["packages"]["absent"] == len(pins)
    assert status == 0 and result["ok"] is True and "verdict: the DMP's bits" in out.out
    assert result["kernels"] == mcexp.kernels()
    assert (result["torch"] is None) == (importlib.util.find_spec("torch") is None)


def test_unpinned_kernels_fail_the_verdict():
    env = {k: v for k, v in os.environ.items() if k != "NPY_DISABLE_CPU_FEATURES"}
    env["MCEXP_NATIVE_KERNELS"] = "1"
    proc = subprocess.run(
        [sys.executable, "-m", "mcexp.studies.doctor"],
        env=env,
        capture_output=True,
        text=True,
        check=False,
    )
    result = json.loads(proc.stdout.strip().splitlines()[-1])
    assert proc.returncode == 1 and result["ok"] is False
    assert result["kernels"] == {"pinned": False, "why": "MCEXP_NATIVE_KERNELS=1"}
    assert "kernels: NOT pinned (MCEXP_NATIVE_KERNELS=1)" in proc.stdout


@pytest.mark.parametrize(
    ("text", "error"),
    [
        ("numpy>=2\n", "requirements.lock:1: not a pin (name==version): 'numpy>=2'"),
        ("# nothing\n\n", "requirements.lock: no pins (name==version lines)"),
    ],
)
def test_a_lock_that_pins_nothing_readable_is_one_line(tmp_path, capsys, text, error):
    status, out, _ = _doctor(capsys, "--lock", str(_lock(tmp_path, text)))
    assert status == 2 and out.err.strip().splitlines()[-1].endswith(error)
    assert "Traceback" not in out.err


def test_a_missing_lock_is_one_line(tmp_path, capsys):
    status, out, _ = _doctor(capsys, "--lock", str(tmp_path / "absent.lock"))
    assert status == 2 and "absent.lock: no such file" in out.err.strip().splitlines()[-1]


@pytest.fixture(scope="module")
def tiny_jobs(tmp_path_factory):
    """A tiny robust DMP job of four updates, and a straight insertion's (nothing trained)."""
    root = tmp_path_factory.mktemp("doctor")
    four = [w for w in TINY if not w.startswith("budget.updates=")] + ["budget.updates=4"]
    run_job(compose_config(["+task=pih", "method=robust", *four]), root / "robust", progress=False)
    run_job(compose_config(["+task=pih", "method=straight", *TINY]), root / "straight")
    return root


def _pinned_and_locked(result) -> bool:
    return bool(result["kernels"]["pinned"] and not result["packages"]["off"])


def test_a_jobs_first_updates_trained_again_are_its_committed_curve(tiny_jobs, capsys):
    """Two updates trained alone are the first two of the four-update job, every column to
    the last bit: its training does not depend on the budget's end."""
    job = tiny_jobs / "robust"
    assert len(read_curve(job)) == 4
    status, out, result = _doctor(capsys, "--train", str(job))
    (trained,) = result["train"]
    assert trained["method"] == "robust" and trained["rows"] == 2
    assert trained["same"] is True and trained["difference"] is None
    assert f"train: {job} (robust), its first 2 updates: as committed, to the last bit" in out.out
    assert result["ok"] is _pinned_and_locked(result) and status == (0 if result["ok"] else 1)


def test_a_curve_off_by_one_ulp_is_found_and_fails_the_verdict(tiny_jobs, tmp_path, capsys):
    job = tmp_path / "robust"
    shutil.copytree(tiny_jobs / "robust", job)
    rows = list(csv.DictReader((job / "curve.csv").open()))
    nudged = np.nextafter(float(rows[1]["mean_total"]), np.inf)
    rows[1]["mean_total"] = repr(float(nudged))
    with (job / "curve.csv").open("w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)
    trained = retrain(job)
    assert trained["same"] is False
    assert trained["difference"].startswith("update 2, mean_total: ")
    assert trained["difference"].endswith(f" against {float(nudged)!r}")
    status, out, result = _doctor(capsys, "--train", str(job))
    assert status == 1 and result["ok"] is False
    assert "DIFFER: update 2, mean_total" in out.out and "verdict: bits differ" in out.out


def test_train_refuses_an_untrained_job_and_a_missing_folder_in_one_line(tiny_jobs, capsys):
    status, out, _ = _doctor(capsys, "--train", str(tiny_jobs / "straight"))
    assert status == 2 and out.err.strip().splitlines()[-1].endswith(
        "method=straight trains nothing (a DMP or PPO job)"
    )
    status, out, _ = _doctor(capsys, "--train", str(tiny_jobs / "absent"))
    assert status == 2 and out.err.strip().splitlines()[-1].endswith(
        "absent: no finished job there (a job's folder or a sweep's)"
    )
    assert "Traceback" not in out.err


def test_train_of_a_sweep_retrains_every_job_below_it_that_trains(tiny_jobs, capsys):
    """A folder of job folders: the robust job is retrained, the straight insertion left
    out and counted."""
    status, out, result = _doctor(capsys, "--train", str(tiny_jobs))
    assert status == (0 if _pinned_and_locked(result) else 1)
    assert [t["job"] for t in result["train"]] == [str(tiny_jobs / "robust")]
    assert result["train"][0]["same"] is True and result["train_left_out"] == 1
    assert "train: 1 job(s) of the sweeps left out" in out.out
