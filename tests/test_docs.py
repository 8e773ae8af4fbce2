"""The docs: the book's pages and their examples, what the book stage depends on, and no doc
that speaks of when or on which session it was measured."""

import ast
import io
import re
import tokenize
from pathlib import Path

import yaml

ROOT = Path(__file__).resolve().parents[1]
BOOK = ROOT / "book"
# Wording that ties a doc to the moment or the session it was written in: a doc says what ran,
# with which command and on what hardware, instead.
SESSION_RELATIVE = [
    "today",
    "yesterday",
    "this session",
    "last session",
    "the session before",
    "previous session",
    "latest run",
    "last run",
    "the run before",
    "the run just before",
    "the one before",
    "last measurement",
    "this machine ran",
    "measured on this machine",
    "on this machine with",
    "not met on this machine",
    "this machine's rate",
    "this machine's speed",
    "now the default",
    "the new default",
]
NOW = re.compile(r"\bnow\b", flags=re.I)


def _matches(printed: str, stated: str) -> bool:
    """``printed`` says what the doc's comment ``stated`` says; a stated number matches to
    the digits it gives (``4.485`` matches 4.4847…)."""
    got, want = printed.split(), stated.split()
    if len(got) != len(want):
        return False
    for g, w in zip(got, want, strict=True):
        try:
            digits = len(w.split(".")[1]) if "." in w else 0
            if abs(float(g) - float(w)) > 0.5 * 10.0**-digits:
                return False
        except ValueError:
            if g != w:
                return False
    return True


def markdown_docs() -> list[Path]:
    return [
        ROOT / "README.md",
        *sorted(BOOK.glob("*.md")),
        *sorted((ROOT / "notebooks").glob("*.md")),
    ]


def python_doc_text(path: Path) -> str:
    """A module's docstrings and comments: the prose a reader of the code reads."""
    source = path.read_text()
    tree = ast.parse(source)
    nodes = [
        tree,
        *(
            n
            for n in ast.walk(tree)
            if isinstance(n, ast.FunctionDef | ast.AsyncFunctionDef | ast.ClassDef)
        ),
    ]
    docs = [ast.get_docstring(n) or "" for n in nodes]
    tokens = tokenize.generate_tokens(io.StringIO(source).readline)
    comments = [t.string for t in tokens if t.type == tokenize.COMMENT]
    return "\n".join(docs + comments)


def session_wording(text: str) -> list[str]:
    flat = " ".join(text.split()).lower()
    found = [p for p in SESSION_RELATIVE if p in flat]
    return found + (["now"] if NOW.search(flat) else [])


def test_the_phrase_check_catches_what_it_is_for():
    assert session_wording("the latest run gave 0.9; the run\nbefore, 1.0") == [
        "latest run",
        "the run before",
    ]
    assert session_wording("`fast` is now the default") == ["now the default", "now"]
    assert session_wording("measured with make repro on a 2-core VM (commit 712256f)") == []
    assert python_doc_text(ROOT / "mcexp" / "cli.py").startswith("``mcexp <command>``")


def test_no_doc_speaks_of_the_session_or_the_day_it_was_measured():
    bad = {}
    for path in markdown_docs():
        if found := session_wording(path.read_text()):
            bad[str(path.relative_to(ROOT))] = found
    for path in sorted((ROOT / "mcexp").rglob("*.py")):
        if found := session_wording(python_doc_text(path)):
            bad[str(path.relative_to(ROOT))] = found
    for path in sorted((ROOT / "conf").rglob("*.yaml")):
        comments = "\n".join(re.findall(r"#.*$", path.read_text(), flags=re.M))
        if found := session_wording(comments):
            bad[str(path.relative_to(ROOT))] = found
    assert not bad, bad


def test_the_book_does_not_include_the_readme_and_its_stage_names_every_page():
    toc = (BOOK / "_toc.yml").read_text()
    listed = set(re.findall(r"(?:root|file): (\S+)\s*$", toc, flags=re.M))
    pages = {p.stem for p in BOOK.glob("*.md")}
    assert {n for n in listed if not n.startswith("notebooks/")} == pages
    for page in [*BOOK.glob("*.md"), *(ROOT / "notebooks").glob("*.md")]:
        assert "README" not in page.read_text(), f"{page.name} still leans on the README"
    deps = yaml.safe_load((ROOT / "dvc.yaml").read_text())["stages"]["book"]["deps"]
    assert "README.md" not in deps and "notebooks" in deps
    assert {f"book/{p}.md" for p in pages} <= set(deps)
    for dep in deps:
        if not dep.startswith("results/"):
            assert (ROOT / dep).exists(), dep
    text = "".join(p.read_text() for p in BOOK.glob("*.md"))
    for path in re.findall(r"^```\{figure\} (\S+)", text, flags=re.M):
        assert f"book/{path}" in deps, path


def test_every_page_a_doc_link_names_exists():
    for path in [*BOOK.glob("*.md"), *(ROOT / "notebooks").glob("*.md")]:
        for target in re.findall(r"\{doc\}`([^`<]+)`", path.read_text()):
            assert target.startswith("/"), (path.name, target)
            assert (BOOK / f"{target[1:]}.md").exists(), (path.name, target)


def test_the_package_page_python_examples_print_what_they_say():
    text = (BOOK / "library.md").read_text()
    blocks = re.findall(r"```python\n(.*?)```", text, flags=re.S)
    assert blocks, "the package page has no python example"
    stated_total = 0
    for block in blocks:
        stated = re.findall(r"print\(.*\)\s+# (.+)$", block, flags=re.M)
        printed: list[str] = []
        env = {"print": lambda *a, out=printed: out.append(" ".join(map(str, a)))}
        exec(compile(block, "library.md", "exec"), env)
        assert len(printed) == len(stated), (printed, stated)
        for got, want in zip(printed, stated, strict=True):
            assert _matches(got, want), (got, want)
        stated_total += len(stated)
    assert stated_total >= 2  # both examples state their output


def test_the_own_task_example_is_one_valid_config_file(tmp_path):
    from mcexp.experiment.app import precheck

    text = (BOOK / "add_task.md").read_text()
    block = re.search(
        r"```yaml\n(# @package _global_\ntask:\n  name: three_pegs.*?)```", text, flags=re.S
    )
    assert block, "the book lost its own-task example"
    (tmp_path / "task").mkdir()
    (tmp_path / "task" / "three_pegs.yaml").write_text(block.group(1))
    assert precheck(["-cd", str(tmp_path), "+task=three_pegs", "-m"]) == 2
    assert precheck(["--config-dir", str(tmp_path), "+task=three_pegs"]) == 1
