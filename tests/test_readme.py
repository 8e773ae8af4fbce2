"""The README's example runs as written."""

import re
from pathlib import Path


def test_readme_python_example_runs():
    text = (Path(__file__).parents[1] / "README.md").read_text()
    blocks = re.findall(r"```python\n(.*?)```", text, flags=re.S)
    assert blocks, "README has no python example"
    for block in blocks:
        exec(compile(block, "README.md", "exec"), {})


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
