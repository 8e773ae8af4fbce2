"""The Jupyter Book: a warning-free offline build on the tiny results, checked in Chromium;
the notebooks' stand-ins for absent results."""

import contextlib
import os
import re
import shutil
import subprocess
import sys
import threading
from pathlib import Path

import pytest
from conftest import report_once

ROOT = Path(__file__).resolve().parents[1]
JB = Path(sys.executable).parent / "jupyter-book"
CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
CHAPTERS = [
    "intro",
    "notebooks/01_model",
    "notebooks/02_cost",
    "notebooks/03_dmp_bbo",
    "notebooks/04_physics",
    "notebooks/11_calibration",
    "notebooks/05_table1",
    "notebooks/06_friction",
    "notebooks/07_stability",
    "notebooks/08_success_maps",
    "notebooks/09_sensitivity",
    "notebooks/10_reality_gap",
    "notebooks/12_baselines",
    "notebooks/13_terminal",
    "notebooks/14_drake",
    "findings",
    "performance",
    "usage",
    "library",
    "reproduce",
    "add_task",
]

needs_jupyter_book = pytest.mark.skipif(
    not JB.exists(), reason="jupyter-book is not installed (book extra)"
)


def _report_beside(request, tmp_path_factory, results: Path) -> threading.Thread | None:
    """Where this session also tests the report of the tiny results, build it now, beside the
    book (each a process of its own, a core each), rather than after: a worker that asks for
    it later finds it built instead of waiting the report's minute.  A failure is kept for
    the tests that ask (:func:`conftest.once_per_session`)."""
    if not any("tiny_report" in getattr(i, "fixturenames", ()) for i in request.session.items):
        return None

    def build() -> None:
        with contextlib.suppress(BaseException):
            report_once(tmp_path_factory, results)

    thread = threading.Thread(target=build, name="tiny report", daemon=True)
    thread.start()
    return thread


SOURCES: dict[str, set[str]] = {}
"""The files under ``notebooks/`` and ``book/`` (but ``book/_build``) before and after the
``built`` fixture's build."""


def _sources() -> set[str]:
    files = [*(ROOT / "notebooks").rglob("*"), *(ROOT / "book").rglob("*")]
    build = ROOT / "book" / "_build"
    return {str(f.relative_to(ROOT)) for f in files if build not in f.parents and f != build}


@pytest.fixture(scope="module")
def built(request, tiny_results, tmp_path_factory):
    """The book built on the tiny results, which hold every stage the notebooks read (each
    page reads results, none runs a stand-in: those are checked on their own below)."""
    report = _report_beside(request, tmp_path_factory, tiny_results)
    out = tmp_path_factory.mktemp("book")
    subprocess.run(
        ["make", "-s", "book/_static/mathjax/tex-chtml.js"], cwd=ROOT, check=True, timeout=300
    )
    before = _sources()
    env = {
        **os.environ,
        "MCEXP_RESULTS": str(tiny_results),
        "MCEXP_NOTEBOOK_CACHE": str(out / "standins"),
    }
    proc = subprocess.run(
        [
            str(JB),
            "build",
            str(ROOT / "book"),
            "--path-output",
            str(out),
            "--warningiserror",
            "--keep-going",
        ],
        env=env,
        text=True,
        capture_output=True,
        timeout=1500,
        check=False,
    )
    if report is not None:
        report.join()
    SOURCES.update(before=before, after=_sources())
    assert proc.returncode == 0, proc.stdout[-4000:] + proc.stderr[-2000:]
    return out / "_build" / "html", proc.stdout + proc.stderr


@needs_jupyter_book
def test_every_chapter_is_built_without_warnings(built):
    html, log = built
    for chapter in CHAPTERS:
        assert (html / f"{chapter}.html").exists(), chapter
    assert not re.search(r"^\S+: WARNING:", log, flags=re.M)  # Sphinx warnings
    assert "is absent" not in (html / "notebooks" / "05_table1.html").read_text()
    physics = (html / "notebooks" / "04_physics.html").read_text()
    assert physics.count("<video") == 2 and "base: <b>" in physics and "robust: <b>" in physics
    assert "results: results/fidelity/summary.csv" in physics and "agreement" in physics
    # no page prints this machine's folders
    for page in (html / "notebooks").glob("*.html"):
        assert str(ROOT) not in page.read_text(), page.name
    # the tiny results hold every stage the pages read: none runs a stand-in (the training,
    # budget, samples and start studies aside, which the book shows only where present)
    for page in (html / "notebooks").glob("*.html"):
        text = page.read_text()
        for outside in ("training", "budget", "samples", "start"):
            text = text.replace(f"results/{outside} is absent", "")
        assert "is absent" not in text, page.name
    calibration = (html / "notebooks" / "11_calibration.html").read_text()
    assert "results: results/calibration" in calibration and "is absent" not in calibration
    assert "Chosen: peg_length" in calibration and "observations, as predictions" in calibration
    gap = (html / "notebooks" / "10_reality_gap.html").read_text()
    assert gap.count("<video") == 1 and ", proxy <b>" in gap and "is absent" not in gap
    assert "grasp_offset" in gap and "an assumption" in gap  # the proxy's ranges, and why
    assert "One set of values for every row" in calibration
    # the findings are the book's own page now, with the recorded Table I figure
    findings = (html / "findings.html").read_text()
    assert "Base rows consistent with the paper" in findings and "table1_seeds.png" in findings
    assert (html / "_images" / "table1_seeds.png").exists()
    performance = (html / "performance.html").read_text()
    assert "Rollouts to convergence" in performance and "2-core" in performance


@needs_jupyter_book
def test_building_the_book_writes_nothing_beside_its_sources(built):
    """The pages execute in ``notebooks/``, a dependency of the ``book`` stage: a file they
    left there (a rendered video, say) would make the stage look changed to DVC after every
    build, and on a fresh clone, which lacks it."""
    assert SOURCES["after"] - SOURCES["before"] == set()


@needs_jupyter_book
def test_the_book_needs_no_network(built):
    html, _ = built
    assert (html / "_static" / "mathjax" / "tex-chtml.js").exists()
    for page in html.rglob("*.html"):
        text = page.read_text()
        remote = re.findall(r'(?:src|href)="(https?://[^"]+\.(?:js|css|mp4|png|svg))"', text)
        assert not remote, f"{page.name} loads {remote[:3]}"


@needs_jupyter_book
@pytest.mark.skipif(CHROMIUM is None, reason="Chromium is absent (Debian package chromium)")
def test_table1_page_renders_in_chromium_offline(built, tmp_path):
    html, _ = built
    page = html / "notebooks" / "05_table1.html"
    dom = chromium_dom(page, tmp_path / "profile")
    assert "<table" in dom and "Paper: base, robust" in dom  # the table
    assert re.search(r"<img[^>]+src=\"data:image/png|<img[^>]+\.png", dom)  # a figure
    assert "mjx-container" in dom  # MathJax rendered the math ...
    assert "\\frac{\\hat p" not in re.sub(r"<script.*?</script>", "", dom, flags=re.S)  # no TeX


PROBE = """<!DOCTYPE html><html><body><pre id="results"></pre><script>
const pages = PAGES;
const results = {};
let pending = pages.length;
function measure(doc) {
  const column = doc.querySelector("article.bd-article") || doc.querySelector("main") || doc.body;
  const right = column.getBoundingClientRect().right + 1;
  const clipped = [];
  doc.querySelectorAll("div.cell_output table, div.cell_output pre, div.cell_output img,"
      + " div.cell_output video, article table, article img, article mjx-container[display]")
      .forEach((el) => {
    const box = el.getBoundingClientRect();
    if (box.width > 0 && (box.right > right || el.scrollWidth > el.clientWidth + 1)) {
      const text = (el.innerText || el.getAttribute("src") || "").slice(0, 40);
      clipped.push(`${el.tagName} ${Math.round(box.right)} > ${Math.round(right)}: ${text}`);
    }
  });
  return {column: Math.round(right), clipped: clipped};
}
for (const page of pages) {
  const frame = document.createElement("iframe");
  frame.style.width = "1280px";
  frame.style.height = "1000px";
  frame.onload = () => setTimeout(() => {
    results[page] = measure(frame.contentDocument);
    if (--pending === 0) {
      document.getElementById("results").textContent = JSON.stringify(results);
    }
  }, 3000);
  frame.src = page;
  document.body.appendChild(frame);
}
</script></body></html>"""
"""Loads every page in a 1280 px frame; after each has loaded (and MathJax typeset), lists
every table, printed output, image, video and displayed equation that runs past the article's
column or scrolls inside its own box, as JSON in ``#results``."""

WIDE = """<html><body><main><article class="bd-article" style="width: 700px">
<div class="cell_output"><table style="width: 3000px"><tr><td>a wide table</td></tr></table>
</div><mjx-container display="true" style="display: block; overflow-x: auto">
<span style="display: inline-block; width: 3000px">a wide equation</span></mjx-container>
</article></main></body></html>"""
"""A page with a table and a displayed equation (scrolling in its box, as MathJax lays out
an equation too long for the column) four times its column's width: the probe must list
both."""


def chromium_dom(page: Path, profile: Path, width: int = 1280, budget_ms: int = 20000) -> str:
    """``page`` rendered offline in headless Chromium at ``width`` px (its frames may read
    the other pages of its folder): its DOM after ``budget_ms`` of virtual time."""
    proc = subprocess.run(
        [
            CHROMIUM,
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--no-first-run",
            "--disable-background-networking",
            "--disable-component-update",
            "--disable-sync",
            "--allow-file-access-from-files",
            f"--user-data-dir={profile}",
            "--proxy-server=http://127.0.0.1:9",
            "--host-resolver-rules=MAP * ~NOTFOUND",
            f"--window-size={width},1000",
            f"--virtual-time-budget={budget_ms}",
            "--dump-dom",
            page.as_uri(),
        ],
        text=True,
        capture_output=True,
        timeout=300,
        check=False,
    )
    return proc.stdout


@needs_jupyter_book
@pytest.mark.skipif(CHROMIUM is None, reason="Chromium is absent (Debian package chromium)")
def test_no_table_figure_or_output_runs_past_the_column_at_1280_px(built, tmp_path):
    import html as markup
    import json

    html, _ = built
    (html / "wide.probe.html").write_text(WIDE)
    pages = [f"{chapter}.html" for chapter in CHAPTERS] + ["wide.probe.html"]
    probe = html / "pages.probe.html"
    probe.write_text(PROBE.replace("PAGES", json.dumps(pages)))
    try:
        dom = chromium_dom(probe, tmp_path / "profile", budget_ms=120000)
    finally:
        probe.unlink()
        (html / "wide.probe.html").unlink()
    found = re.search(r'<pre id="results">(.*?)</pre>', dom, flags=re.S)
    assert found and found.group(1), "the measurement did not run"
    results = json.loads(markup.unescape(found.group(1)))
    assert set(results) == set(pages)
    wide = results["wide.probe.html"]["clipped"]
    assert [c.split()[0] for c in wide] == ["TABLE", "MJX-CONTAINER"], wide  # the probe sees both
    for chapter in CHAPTERS:
        seen = results[f"{chapter}.html"]
        assert 600 < seen["column"] <= 1280, (chapter, seen)  # the article's column at 1280 px
        assert seen["clipped"] == [], f"{chapter}: {seen['clipped']}"


def test_absent_stages_run_small_stand_ins_into_the_cache(tmp_path, monkeypatch, capsys):
    """Where a stage's results are absent, the notebooks' helpers run it small into the
    notebooks' cache and say so: here on an empty results folder, with the runs recorded
    (not run) and each sweep checked by the app's precheck."""
    from mcexp import notebook
    from mcexp.experiment.app import precheck

    cache = tmp_path / "cache"
    monkeypatch.setenv("MCEXP_RESULTS", str(tmp_path / "results"))
    monkeypatch.setenv("MCEXP_NOTEBOOK_CACHE", str(cache))
    ran = []

    def record(args, **kwargs):
        ran.append(args[2:] if args[0] == sys.executable else args)
        if "mcexp.studies.convergence" in args:  # what the study writes, for the reader
            out = Path(args[args.index("--out") + 1])
            out.mkdir(parents=True)
            for name in ("convergence", "curves", "summary"):
                (out / f"{name}.csv").write_text("rule\nfast\n")
        return subprocess.CompletedProcess(args, 0, "", "")

    monkeypatch.setattr(notebook, "_stand_in", lambda args: record(args))
    monkeypatch.setattr(notebook.subprocess, "run", record)
    found = notebook.sensitivity_results()
    assert found == {"probe": cache / "sensitivity", "trained": cache / "sensitivity"}
    probe, *sweeps = ran
    assert probe == ["mcexp.studies.sensitivity", "--out", str(cache / "sensitivity"), "--quick"]
    for args, name in zip(sweeps, ("trained", "trained_theta"), strict=True):
        assert args[0] == "mcexp" and set(notebook.SMALL) <= set(args)
        assert f"hydra.sweep.dir={cache / 'sensitivity' / name}" in args
    assert [precheck(args[1:]) for args in sweeps] == [6, 4]  # base, robust x frames or sigmas
    ran.clear()
    per_job, _, _ = notebook.convergence()
    pih, study = ran
    assert pih[:3] == ["mcexp", "+task=pih", "-m"] and pih[-1] == f"hydra.sweep.dir={cache / 'pih'}"
    assert set(notebook.SMALL) <= set(pih) and precheck([a for a in pih[1:] if a != "-m"]) == 1
    assert study == [
        "mcexp.studies.convergence",
        str(cache / "pih"),
        "--out",
        str(cache / "convergence"),
    ]
    assert list(per_job["rule"]) == ["fast"]
    out = capsys.readouterr().out
    assert (
        "results/sensitivity/probe.csv is absent: ran the quick probe grid instead into "
        "<cache>/sensitivity" in out
    )
    assert "results/pih is absent: ran a small configuration instead" in out
    assert "results/convergence is absent: the study of the stand-in pih sweep" in out


def test_the_exploration_section_reads_the_stage_or_studies_the_ppo_jobs_at_hand(
    tmp_path, monkeypatch, capsys
):
    """No PPO sweep and no stage: the section says so and shows nothing (PPO has no small
    stand-in); a PPO sweep at hand but no stage: the study runs on it into the cache."""
    from mcexp import notebook

    results, cache = tmp_path / "results", tmp_path / "cache"
    monkeypatch.setenv("MCEXP_RESULTS", str(results))
    monkeypatch.setenv("MCEXP_NOTEBOOK_CACHE", str(cache))
    ran = []
    monkeypatch.setattr(notebook, "_stand_in", lambda args: ran.append(args))
    assert notebook.exploration() is None and ran == []
    assert "results/exploration is not in this build and no PPO sweep is" in capsys.readouterr().out
    job = results / "pih_rl" / "method=ppo,seed=0"
    job.mkdir(parents=True)
    (job / "metrics.json").write_text("{}")

    def study(args):
        ran.append(args)
        out = Path(args[args.index("--out") + 1])
        out.mkdir(parents=True)
        (out / "episodes.csv").write_text("job,mode\npih_rl/method=ppo,seed=0,mean\n")

    monkeypatch.setattr(notebook, "_stand_in", study)
    table = notebook.exploration()
    assert ran == [
        ["mcexp.studies.exploration", str(results / "pih_rl"), "--draws", "2", "--out"]
        + [str(cache / "exploration")]
    ]
    assert list(table["mode"]) == ["mean"]
    assert "results/exploration is absent: priced the PPO jobs" in capsys.readouterr().out


def test_make_book_rebuilds_every_page():
    """``make book`` builds with ``--all``: Sphinx alone rebuilds only the pages whose source
    changed, so a second ``make book RESULTS=<other folder>`` (or a book stage run again
    because results changed) would keep every unchanged notebook's page of the last build."""
    dry = subprocess.run(
        ["make", "-n", "book", "RESULTS=results"],
        cwd=ROOT,
        capture_output=True,
        text=True,
        check=True,
        timeout=60,
    ).stdout
    (command,) = dry.split("jupyter-book build book")[1:]  # the one build, and its options
    assert "--all" in command.split("\n\n")[0], dry
