"""The command line (:mod:`mcexp.analysis.report.cli`): the proxy sections of
``report.md`` from a transfer folder, and a bad transfer folder refused in one line.

Every expectation is computed here independently (closed forms, hand-made trial outcomes),
not copied from the code under test.
"""

import shlex

import pandas as pd
import pytest
from report_helpers import (
    FRICTION,
    expected_pairs,
    friction_outcome,
    write_friction,
    write_proxy_jobs,
    write_transfer,
)

import mcexp.analysis.report.figures as report_figures
from mcexp.analysis import plots
from mcexp.analysis.report.cli import main
from mcexp.analysis.report.collect import collect
from mcexp.experiment.provenance import made_by


def test_report_cli_with_transfer_writes_the_proxy_sections(tmp_path, monkeypatch, capsys):
    results = tmp_path / "results"
    write_proxy_jobs(results)
    write_friction(results)
    df = collect([results])
    write_transfer(tmp_path / "transfer", df, friction_outcome)
    monkeypatch.setattr(report_figures, "policy_figures", lambda *a, **k: [])  # no MuJoCo here
    stamps = []
    real_stamp = plots._stamp  # what writes every stamp, the one save() adds included

    def spy(fig, text, box):
        stamps.append(text)
        return real_stamp(fig, text, box)

    monkeypatch.setattr(plots, "_stamp", spy)
    out = tmp_path / "report"
    argv = [str(results), "--transfer", str(tmp_path / "transfer"), "--out", str(out)]
    main(argv)
    assert "proxy_rows: 2" in capsys.readouterr().out
    # every figure names the command that made it, the commit and the machine
    pngs = list(out.rglob("*.png"))
    assert pngs and len(stamps) == len(pngs)
    assert set(stamps) == {made_by(shlex.join(["mcexp", "report", *argv]))}
    text = (out / "report.md").read_text()
    assert "## Table I in the proxy world" in text
    assert "pad friction ±30 %, each arm's impedance stiffness k_c ±20 %" in text
    assert "set points 0–20 ms late), and a camera bias within ±0.5 mm" in text
    assert "- met: (a) robust > base in the proxy on every row" in text
    assert "- not measured: (b) robust_dr >= robust" in text
    assert "### Friction cross-test in the proxy world" in text
    assert "| DMP_0.05 | 9 / 7 | 12 / 10 |" in text and "of 20 trials per cell" in text
    assert text.index("## Friction study") < text.index("### Friction cross-test in the proxy")
    assert "## Gap sensitivity: one proxy range at a time" in text
    assert "- pih 0.128 base (sim 15/60, 3 seeds): k_c −20 %: −9; latency 20 ms: −6" in text
    assert "- `gaps.png`" in text
    saved = pd.read_csv(out / "table1_proxy.csv")
    assert list(saved["robust_proxy_k"]) == [57, 45]
    assert list(saved["b"]) == [
        expected_pairs(("pih", 0.385), "base", "robust")[0],
        expected_pairs(("pih", 0.128), "base", "robust")[0],
    ]
    assert "48/60" in (out / "table1_proxy.md").read_text()
    assert (out / "table1_proxy.tex").read_text().startswith("\\begin{tabular}")
    assert (out / "gaps.png").stat().st_size > 20_000
    gaps = pd.read_csv(out / "gaps.csv")
    assert len(gaps) == 5 and "friction" not in " ".join(gaps["policy"])
    assert "| pih 0.128 base | 3 | 60 | 15/60 | −9 |" in (out / "gaps.md").read_text()
    friction = pd.read_csv(out / "friction_proxy.csv")
    assert sorted(friction["proxy_k"]) == sorted(p for _, p in FRICTION.values())


def test_report_cli_transfer_folder_without_trials_fails_in_one_line(tmp_path, capsys):
    write_proxy_jobs(tmp_path / "results")
    (tmp_path / "empty").mkdir()
    with pytest.raises(SystemExit) as err:
        main([str(tmp_path / "results"), "--transfer", str(tmp_path / "empty")])
    assert err.value.code == 2
    message = capsys.readouterr().err
    assert "no trials_proxy.csv in" in message and message.count("\n") == 1
