"""A damaged job folder is refused: every command that reads job folders, and the notebooks'
helpers, stop at a cut-off, emptied, overwritten or column-less file with exit status 2 and
one line on stderr naming the file and what is wrong, never a traceback."""

import shutil
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from conftest import TINY
from hydra import compose, initialize_config_dir

from mcexp import cli, notebook
from mcexp.experiment.app import CONF_DIR
from mcexp.experiment.job import run_job
from mcexp.experiment.jobfolder import RL_ARRAYS, read_rl_policy, refusing_damage

TEXT = ("metrics.json", "config.yaml", "curve.csv", "trials.csv", "trials_proxy.csv")
NPZ = ("policy.npz", "nominal.npz", "frames.npz")
CSV = ("curve.csv", "trials.csv", "trials_proxy.csv")
REQUIRED = {"curve.csv": "update", "trials.csv": "success", "trials_proxy.csv": "success"}
"""A column each table's readers need, dropped to damage it."""
INVALID = {
    ".json": b'{"task": "pih",, "method": "robust"}\n',
    ".yaml": b"task: [pih\n  method: {robust\n",
    ".csv": b'trial,success\n0,"True\n',
    ".npz": b"PK\x03\x04" + b"\x00" * 60,
}
"""A file of the right kind's first bytes that no parser takes: JSON, YAML and CSV that do not
parse, a zip header with nothing behind it."""
READS = {
    "report": ("metrics.json", "config.yaml", "curve.csv", "trials.csv"),
    "upgrade": (*TEXT, *NPZ),
    "compare": ("metrics.json", "config.yaml", "curve.csv", "trials.csv"),
    "baselines": ("metrics.json", "config.yaml", "curve.csv", "trials.csv", "frames.npz"),
    "replay": ("metrics.json", "config.yaml", "curve.csv", "trials.csv", "policy.npz"),
}
"""The job's files each command reads in this module's folder (a robust DMP on a Table I row
tested in the proxy world too): ``mcexp upgrade`` reads them all (:class:`JobResult`)."""
LATE = {("report", "trials.csv")}
"""Files a command reads after a second's work (the report's trials, after its headline
figure): one damage of each class only."""


def cases(*kinds: str) -> list[tuple[str, str, str]]:
    """``(command, file, damage)`` for each file each command reads (a table's columns only
    for its tables)."""
    columns = {"wrong columns", "no required column"}
    return [
        (command, name, how)
        for command, files in READS.items()
        for name in files
        for how in kinds
        if (name in CSV or how not in columns) and ((command, name) not in LATE or how == kinds[0])
    ]


@pytest.fixture(scope="module")
def sweep(tmp_path_factory):
    """A sweep folder of one finished job, every file of the folder in it but the RL policy."""
    with initialize_config_dir(config_dir=str(CONF_DIR), version_base="1.3"):
        cfg = compose("config", overrides=["+task=pih", *TINY, "world=proxy"])
    root = tmp_path_factory.mktemp("damaged") / "sweep"
    run_job(cfg, root / "job")
    return root


def argv(command: str, a: Path, out: Path) -> list[str]:
    """``mcexp COMMAND`` on the sweep ``a`` (``compare``: against an intact copy of it)."""
    if command == "compare":
        shutil.copytree(a, out / "b")
    return {
        "report": ["report", str(a), "--out", str(out / "report")],
        "upgrade": ["upgrade", str(a)],
        "compare": ["compare", str(a), str(out / "b")],
        "baselines": ["baselines", str(a), "--out", str(out / "baselines")],
        "replay": ["replay", str(a / "job"), "--no-video"],
    }[command]


def truncate(path: Path) -> None:
    """The file's first half, cut within a line (never just after a line's end)."""
    data = path.read_bytes()
    cut = len(data) // 2
    while data[cut - 1 : cut] == b"\n":
        cut -= 1
    path.write_bytes(data[:cut])


def damage(path: Path, how: str) -> str:
    """Damage ``path`` as ``how`` says; returns what the refusal must say is wrong."""
    if how == "truncated":
        truncate(path)
        return "truncated"
    if how == "empty":
        path.write_bytes(b"")
        return "empty file"
    if how == "random bytes":
        path.write_bytes(np.random.default_rng(7).bytes(max(64, path.stat().st_size)))
        return "corrupt"
    if how == "invalid":
        path.write_bytes(INVALID[path.suffix])
        return "corrupt"
    if how == "wrong columns":
        path.write_text("foo,bar\n")
        return f"no column {('update' if path.name == 'curve.csv' else 'trial')!r}"
    assert how == "no required column", how
    column = REQUIRED[path.name]
    pd.read_csv(path).drop(columns=column).to_csv(path, index=False)
    return f"no column {column!r}"


def refusal(capsys, run) -> str:
    """The one line ``run()`` refuses with (exit status 2, no traceback)."""
    with pytest.raises(SystemExit) as exit_:
        run()
    assert exit_.value.code == 2
    err = capsys.readouterr().err
    assert "Traceback" not in err
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    return lines[0]


def refused_by(command, name, how, sweep, tmp_path, capsys) -> None:
    a = tmp_path / "sweep"
    shutil.copytree(sweep, a)
    wrong = damage(a / "job" / name, how)
    line = refusal(capsys, lambda: cli.main(argv(command, a, tmp_path)))
    assert line.startswith(f"mcexp {command}: error: ")
    assert str(a / "job" / name) in line and wrong in line, line


@pytest.mark.parametrize(("command", "name", "how"), cases("truncated"))
def test_a_truncated_file_is_refused(command, name, how, sweep, tmp_path, capsys):
    """The file's first half (a disk that filled up, a copy cut short)."""
    refused_by(command, name, how, sweep, tmp_path, capsys)


@pytest.mark.parametrize(("command", "name", "how"), cases("empty"))
def test_an_empty_file_is_refused(command, name, how, sweep, tmp_path, capsys):
    refused_by(command, name, how, sweep, tmp_path, capsys)


@pytest.mark.parametrize(("command", "name", "how"), cases("random bytes", "invalid"))
def test_a_corrupt_file_is_refused(command, name, how, sweep, tmp_path, capsys):
    """Random bytes, or a file of the right kind's start that does not parse (:data:`INVALID`)."""
    refused_by(command, name, how, sweep, tmp_path, capsys)


@pytest.mark.parametrize(("command", "name", "how"), cases("no required column", "wrong columns"))
def test_a_table_without_its_columns_is_refused(command, name, how, sweep, tmp_path, capsys):
    """A table that lost a column its readers need, or a header of other columns and no row."""
    refused_by(command, name, how, sweep, tmp_path, capsys)


@pytest.mark.parametrize("command", sorted(READS))
def test_the_intact_folder_is_read(command, sweep, tmp_path, capsys):
    """The folder the damage tests start from passes every command (so they can fail)."""
    a = tmp_path / "sweep"
    shutil.copytree(sweep, a)
    try:
        cli.main(argv(command, a, tmp_path))
    except SystemExit as exit_:
        assert exit_.code == 0, capsys.readouterr().err
    assert "error" not in capsys.readouterr().err


def test_a_trials_table_with_a_value_that_is_no_outcome_is_refused(sweep, tmp_path, capsys):
    """A row whose ``success`` is neither True nor False (overwritten in place)."""
    a = tmp_path / "sweep"
    shutil.copytree(sweep, a)
    path = a / "job" / "trials.csv"
    trials = pd.read_csv(path).astype({"success": object})
    trials.loc[1, "success"] = "Tr"
    trials.to_csv(path, index=False)
    line = refusal(capsys, lambda: cli.main(["upgrade", str(a)]))
    assert str(path) in line and "column 'success' holds 'Tr' (row 2)" in line


@pytest.mark.parametrize(
    ("name", "text", "wrong"),
    [
        ("config.yaml", "a scalar\n", "not a YAML mapping"),
        ("config.yaml", "{}\n", "no setting (an empty mapping)"),
        ("metrics.json", "[1, 2]\n", "not a JSON object"),
        ("curve.csv", "\n", "no header"),
        ("trials.csv", "\n", "no header"),
    ],
)
def test_a_file_that_parses_to_the_wrong_shape_is_refused(
    name, text, wrong, sweep, tmp_path, capsys
):
    """Well-formed YAML, JSON or CSV that is not what the file holds: a scalar or an empty
    mapping for the config, a list for the metrics, a table without a header."""
    a = tmp_path / "sweep"
    shutil.copytree(sweep, a)
    path = a / "job" / name
    path.write_text(text)
    line = refusal(capsys, lambda: cli.main(["upgrade", str(a)]))
    assert line.startswith("mcexp upgrade: error: ")
    assert str(path) in line and wrong in line, line


@pytest.mark.parametrize("how", ["truncated", "empty", "random bytes", "invalid", "no array"])
def test_a_damaged_rl_policy_is_refused(how, tmp_path, capsys):
    """``rl_policy.npz``'s reader refuses damage alike, and a command running it exits as the
    others do (``mcexp exploration``, the one command that reads it, on a PPO job: test_rl)."""
    job = tmp_path / "job"
    job.mkdir()
    path = job / "rl_policy.npz"
    np.savez(path, **{name: np.ones(3) for name in RL_ARRAYS})
    assert set(read_rl_policy(job)) == set(RL_ARRAYS)
    if how == "no array":
        np.savez(path, **{name: np.ones(3) for name in RL_ARRAYS[1:]})
        wrong = f"no array {RL_ARRAYS[0]!r}"
    else:
        wrong = damage(path, how)

    def run():
        with refusing_damage("mcexp test"):
            read_rl_policy(job)

    line = refusal(capsys, run)
    assert line.startswith("mcexp test: error: ") and str(path) in line and wrong in line


@pytest.mark.parametrize("how", ["truncated", "empty", "random bytes", "invalid"])
def test_the_notebook_helpers_refuse_a_damaged_file(how, sweep, tmp_path, capsys, monkeypatch):
    """``by_method`` (the metrics), ``success_maps`` (the config, before simulating) and
    ``trial_video`` (the saved frames, before rendering)."""
    monkeypatch.setenv("MCEXP_RESULTS", str(tmp_path / "results"))  # no maps folder: computed
    for helper, name, call in (
        ("by_method", "metrics.json", lambda a: notebook.by_method(a)),
        ("success_maps", "config.yaml", lambda a: notebook.success_maps({"robust": a / "job"})),
        (
            "trial_video",
            "frames.npz",
            lambda a: notebook.trial_video(a / "job", 0, tmp_path / "v.mp4"),
        ),
    ):
        a = tmp_path / helper
        shutil.copytree(sweep, a)
        wrong = damage(a / "job" / name, how)
        line = refusal(capsys, lambda a=a, call=call: call(a))
        assert line.startswith(f"mcexp.notebook.{helper}: error: ")
        assert str(a / "job" / name) in line and wrong in line, line
    assert notebook.by_method(sweep) == {"robust": sweep / "job"}


@pytest.mark.slow
def test_the_console_script_refuses_a_damaged_file_without_a_traceback(sweep, tmp_path):
    import subprocess
    import sys

    a = tmp_path / "sweep"
    shutil.copytree(sweep, a)
    truncate(a / "job" / "trials.csv")
    script = Path(sys.executable).with_name("mcexp")
    proc = subprocess.run([str(script), "upgrade", str(a)], capture_output=True, text=True)
    assert proc.returncode == 2 and "Traceback" not in proc.stderr
    assert proc.stderr.splitlines() == [
        f"mcexp upgrade: error: cannot read CSV file {a / 'job' / 'trials.csv'}: truncated "
        "(its last line has no end)"
    ]
