"""The README's example runs as written."""

import re
from pathlib import Path


def _matches(printed: str, stated: str) -> bool:
    """``printed`` says what the README's comment ``stated`` says; a stated number matches to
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


def test_readme_python_examples_print_what_they_say():
    text = (Path(__file__).parents[1] / "README.md").read_text()
    blocks = re.findall(r"```python\n(.*?)```", text, flags=re.S)
    assert blocks, "README has no python example"
    stated_total = 0
    for block in blocks:
        stated = re.findall(r"print\(.*\)\s+# (.+)$", block, flags=re.M)
        printed: list[str] = []
        env = {"print": lambda *a, out=printed: out.append(" ".join(map(str, a)))}
        exec(compile(block, "README.md", "exec"), env)
        assert len(printed) == len(stated), (printed, stated)
        for got, want in zip(printed, stated, strict=True):
            assert _matches(got, want), (got, want)
        stated_total += len(stated)
    assert stated_total >= 2  # both examples state their output


def test_readme_own_task_example_is_one_valid_config_file(tmp_path):
    from mcexp.experiment.app import precheck

    text = (Path(__file__).parents[1] / "README.md").read_text()
    block = re.search(
        r"```yaml\n(# @package _global_\ntask:\n  name: three_pegs.*?)```", text, flags=re.S
    )
    assert block, "README lost its own-task example"
    (tmp_path / "task").mkdir()
    (tmp_path / "task" / "three_pegs.yaml").write_text(block.group(1))
    assert precheck(["-cd", str(tmp_path), "+task=three_pegs", "-m"]) == 2
    assert precheck(["--config-dir", str(tmp_path), "+task=three_pegs"]) == 1
