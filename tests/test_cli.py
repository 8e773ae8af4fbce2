"""Every entry point refuses bad input in one line, with exit status 2, before any work."""

import importlib
import importlib.util

import pytest
from conftest import ROOT, TINY
from hydra import compose, initialize_config_dir

from mcexp import cli
from mcexp.cli import COMMANDS
from mcexp.experiment.app import precheck
from mcexp.experiment.config import CONF_DIR, ConfigError
from mcexp.experiment.job import run_job


@pytest.fixture(scope="module")
def job(tmp_path_factory):
    with initialize_config_dir(config_dir=str(CONF_DIR), version_base="1.3"):
        cfg = compose("config", overrides=["+task=pih", *TINY])
    out = tmp_path_factory.mktemp("cli") / "sweep" / "job"
    run_job(cfg, out)
    return out


@pytest.fixture
def blocked(tmp_path):
    """A path below a regular file: no folder can be made there."""
    (tmp_path / "file").write_text("")
    return tmp_path / "file" / "out"


def refused(capsys, module: str, argv: list[str]) -> str:
    main = importlib.import_module(module).main
    with pytest.raises(SystemExit) as err:
        main(argv)
    assert err.value.code == 2
    text = capsys.readouterr().err.strip()
    assert text and "Traceback" not in text
    return text.splitlines()[-1]


@pytest.mark.parametrize(
    "module",
    [
        "mcexp.analysis.report.cli",
        "mcexp.studies.maps",
        "mcexp.studies.transfer",
        "mcexp.studies.fidelity",
        "mcexp.studies.convergence",
    ],
)
def test_an_unwritable_out_is_refused_before_any_work(module, job, blocked, capsys):
    line = refused(capsys, module, [str(job.parent), "--out", str(blocked)])
    assert f"--out {blocked}: cannot write in" in line and "not a folder" in line


READS_FOLDERS = {
    "report": ["--out", "{out}"],
    "compare": ["{a}"],
    "upgrade": [],
    "baselines": ["--out", "{out}"],
    "maps": ["--out", "{out}"],
    "transfer": ["--out", "{out}"],
    "fidelity": ["--out", "{out}"],
    "convergence": ["--out", "{out}"],
    "validation": ["--out", "{out}"],
    "exploration": ["--out", "{out}"],
    "terminal": ["--out", "{out}"],
    "drake": ["--out", "{out}"],
}
"""The commands that read sweep or job folders (all but ``replay``, which takes one job
folder), with what each needs beside the folder: ``{a}`` an existing folder."""


@pytest.mark.parametrize("name", sorted(READS_FOLDERS))
def test_a_missing_folder_is_named_by_the_command_itself(name, tmp_path, capsys):
    """``mcexp NAME nowhere``: one line, ``mcexp NAME: error: no such folder: nowhere``, exit
    status 2, nothing written."""
    if name == "drake" and importlib.util.find_spec("pydrake") is None:
        pytest.skip("mcexp drake says first that the drake extra is missing")
    missing = tmp_path / "nowhere"
    rest = [w.format(out=tmp_path / "out", a=tmp_path) for w in READS_FOLDERS[name]]
    argv = (
        [name, *rest[:1], str(missing), *rest[1:]]
        if name == "compare"
        else [name, str(missing), *rest]
    )
    with pytest.raises(SystemExit) as err:
        cli.main(argv)
    assert err.value.code == 2
    lines = capsys.readouterr().err.strip().splitlines()
    assert lines[-1].startswith(f"mcexp {name}: error: no such folder: {missing}")
    assert "Traceback" not in "\n".join(lines) and not (tmp_path / "out").exists()


def test_every_folder_reading_command_is_in_the_missing_folder_test():
    no_sweeps = {"replay", "run", "probe", "calibration", "sensitivity", "bench", "doctor", "repro"}
    assert set(READS_FOLDERS) == set(COMMANDS) - no_sweeps


def test_the_sensitivity_probe_refuses_an_unwritable_out(blocked, capsys):
    line = refused(capsys, "mcexp.studies.sensitivity", ["--out", str(blocked)])
    assert "cannot write in" in line


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--trial", "99"], "--trial 99: the job has trials 0 to 1"),
        (["--trial", "-1"], "--trial -1: the job has trials 0 to 1"),
        (["--out", "video"], "--out video: a video path ending in .mp4 or .gif"),
    ],
)
def test_replay_refuses_bad_arguments_before_simulating(job, args, message, capsys):
    line = refused(capsys, "mcexp.experiment.replay", [str(job), *args])
    assert line == f"mcexp replay: error: {message}"


def test_replay_refuses_a_folder_that_is_not_a_job(tmp_path, capsys):
    line = refused(capsys, "mcexp.experiment.replay", [str(tmp_path)])
    assert "is not a finished job folder" in line


def test_bench_refuses_a_missing_convergence_table(tmp_path, capsys):
    line = refused(capsys, "mcexp.studies.bench", ["--convergence", str(tmp_path / "x.csv")])
    assert line.startswith("mcexp bench: error: --convergence ") and "no such file" in line


def test_probe_refuses_an_unknown_field(capsys):
    line = refused(capsys, "mcexp.studies.probe", ["nonsense=1"])
    assert "'nonsense=1': expected KEY=VALUE" in line


@pytest.mark.parametrize("key", ["hydra.run.dir", "hydra.sweep.dir"])
def test_the_app_refuses_an_unwritable_output_folder(key, blocked):
    argv = ["+task=pih", f"{key}={blocked}"] + (["-m"] if "sweep" in key else [])
    with pytest.raises(ConfigError, match=f"{key}={blocked}: cannot write in .*not a folder"):
        precheck(argv)


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["task.mu_hole=inf"], "task.mu_hole=inf: must be a finite number (not nan or inf)"),
        (["optimizer.popsize=100000000"], "optimizer.popsize=100000000, method.scenarios=20, "),
        (["optimizer.adaptation_rate=2"], "optimizer.adaptation_rate=2.0: must be in (0, 1]"),
    ],
)
def test_mcexp_run_refuses_what_cannot_run_before_simulating(args, message, capsys, monkeypatch):
    """Values the checks once let through (an unstable simulation, a MemoryError traceback)
    stop ``mcexp run`` with one line and exit status 2."""
    monkeypatch.setattr("sys.argv", ["mcexp"])
    with pytest.raises(SystemExit) as exit_:
        cli.main(["run", "+task=pih", *args])
    assert exit_.value.code == 2
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"mcexp: error: {message}")


@pytest.mark.parametrize("name", sorted(COMMANDS))
def test_each_mcexp_command_lists_its_arguments(name, capsys):
    """``mcexp NAME --help`` is the module's own parser, named after the subcommand."""
    if name == "run":  # the Hydra app has its own --help
        module = importlib.import_module(COMMANDS[name][0])
        assert module.main is importlib.import_module("mcexp.__main__").main
        return
    with pytest.raises(SystemExit) as exit_:
        cli.main([name, "--help"])
    assert exit_.value.code == 0
    out = capsys.readouterr().out
    assert out.startswith(f"usage: mcexp {name} ") and "options:" in out


def test_mcexp_lists_every_command_and_refuses_an_unknown_one(capsys):
    cli.main([])
    listed = capsys.readouterr().out
    assert all(f"  {name} " in listed for name in COMMANDS)
    with pytest.raises(SystemExit) as exit_:
        cli.main(["reprot"])
    assert exit_.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "unknown command 'reprot'" in err[0] and "report" in err[0]


def test_the_console_script_is_declared():
    import tomllib

    meta = tomllib.loads((ROOT / "pyproject.toml").read_text())
    assert meta["project"]["scripts"] == {"mcexp": "mcexp.cli:main"}


@pytest.mark.slow
def test_the_console_script_refuses_bad_input_in_one_line(tmp_path):
    import subprocess
    import sys
    from pathlib import Path

    script = Path(sys.executable).with_name("mcexp")  # the console script, installed beside python
    proc = subprocess.run(
        [str(script), "replay", str(tmp_path)],
        capture_output=True,
        text=True,
    )
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert "Traceback" not in proc.stderr and "is not a finished job folder" in lines[-1]
