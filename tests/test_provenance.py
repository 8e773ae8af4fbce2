"""What made a figure: the command, the commit and the machine, on every figure the report,
the studies and the book's pages draw."""

import os
import platform
import shutil
import subprocess
import types

import matplotlib.pyplot as plt
import pytest

from mcexp import notebook
from mcexp.analysis import plots
from mcexp.experiment import provenance


def test_made_by_names_the_command_the_commit_and_the_machine():
    line = provenance.made_by("mcexp report results/pih")
    command, commit, machine = line.split(" · ")
    assert command == "mcexp report results/pih"
    assert machine == f"{os.cpu_count()}-core {platform.machine()} machine"
    if shutil.which("git") is None:
        pytest.skip("no git")
    head = subprocess.run(
        ["git", "-C", str(provenance.ROOT), "rev-parse", "--short", "HEAD"],
        capture_output=True,
        text=True,
        check=False,
    ).stdout.strip()
    assert commit == f"commit {head or 'unknown'}"


def _stamps(fig) -> list[str]:
    return [t.get_text() for t in fig.texts if getattr(t, "_mcexp_stamp", False)]


def test_save_stamps_inside_stamping_once_and_not_outside(tmp_path):
    fig, _ = plt.subplots()
    plots.stamp(fig, "first")
    plots.stamp(fig, "second")  # a figure carries one stamp
    assert _stamps(fig) == ["first"]
    plain, _ = plt.subplots()
    plots.save(plain, tmp_path / "plain")
    assert _stamps(plain) == []
    with plots.stamping("outer"):
        with plots.stamping("inner"):
            inner, _ = plt.subplots()
            plots.save(inner, tmp_path / "inner")
        outer, _ = plt.subplots()
        plots.save(outer, tmp_path / "outer")
    assert _stamps(inner) == ["inner"] and _stamps(outer) == ["outer"]
    assert (tmp_path / "inner.png").stat().st_size > 0 and (tmp_path / "inner.svg").exists()


def test_a_book_page_stamps_its_figures_before_the_inline_backend_shows_them(
    monkeypatch, tmp_path, capsys
):
    shown = []

    def flush(*_):  # what the inline backend does after a cell: show, then close
        for number in plt.get_fignums():
            shown.append(_stamps(plt.figure(number)))
        plt.close("all")

    shell = types.SimpleNamespace(events=types.SimpleNamespace(callbacks={"post_execute": [flush]}))
    import IPython

    monkeypatch.setattr(IPython, "get_ipython", lambda: shell)
    monkeypatch.setenv("MCEXP_RESULTS", str(tmp_path))
    line = notebook.stamp_figures("notebooks/05_table1.md")
    assert line == provenance.made_by("notebooks/05_table1.md on results")
    assert capsys.readouterr().out == f"figures on this page: {line}\n"
    notebook.stamp_figures("notebooks/05_table1.md")  # the cell run again: one stamper
    assert len(shell.events.callbacks["post_execute"]) == 2
    plt.close("all")
    plt.subplots()
    plt.subplots()
    for callback in list(shell.events.callbacks["post_execute"]):
        callback()
    assert shown == [[line], [line]]


def test_the_stamp_sits_below_a_legend_under_the_axes():
    fig, ax = plt.subplots()
    ax.plot([0, 1], [0, 1], label="a line")
    legend = fig.legend(loc="upper center", bbox_to_anchor=(0.5, -0.05))
    plots.stamp(fig, "made by a test")
    renderer = fig.canvas.get_renderer()
    (stamp,) = [t for t in fig.texts if getattr(t, "_mcexp_stamp", False)]
    assert stamp.get_window_extent(renderer).y1 <= legend.get_window_extent(renderer).y0
    plt.close(fig)
