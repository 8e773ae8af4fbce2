"""The README: short, in a newcomer's order, and every command and folder it names is real."""

import re
from pathlib import Path

import yaml

from mcexp.cli import COMMANDS

ROOT = Path(__file__).resolve().parents[1]
README = (ROOT / "README.md").read_text()
# The README's sections, in the order a newcomer needs them.
SECTIONS = [
    "Install",
    "A first run",
    "The main run: `make run`",
    "Looking at the results",
    "Where to read next",
]


def _recipe(target: str) -> list[str]:
    """The command lines of a Makefile target."""
    lines = (ROOT / "Makefile").read_text().splitlines()
    start = next(i for i, line in enumerate(lines) if line.startswith(f"{target}:"))
    recipe = []
    for line in lines[start + 1 :]:
        if not line.startswith("\t"):
            break
        recipe.append(line.strip())
    return recipe


def test_the_readme_fits_in_150_lines():
    assert len(README.splitlines()) <= 150


def test_the_readme_sections_come_in_a_newcomers_order():
    headings = re.findall(r"^## (.+)$", README, flags=re.M)
    found = [next((h for h in headings if h.startswith(s)), None) for s in SECTIONS]
    assert None not in found, (SECTIONS, headings)
    assert [headings.index(h) for h in found] == sorted(headings.index(h) for h in found)
    intro = README[: README.index("\n## ")]
    assert re.search(r"!\[[^\]]*\]\(([^)]+\.png)\)", intro), "the introduction has no figure"


def test_the_readme_figure_exists_and_says_what_made_it():
    intro = README[: README.index("\n## ")]
    path = re.search(r"!\[[^\]]*\]\(([^)]+\.png)\)", intro).group(1)
    assert (ROOT / path).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    caption = intro[intro.index(path) :]
    assert "make repro" in caption and "2-core" in caption and "commit" in caption


def code(text: str) -> str:
    """The code of a Markdown text: its fenced blocks without comments, and its inline code."""
    blocks = re.findall(r"^```[a-z]*\n(.*?)^```", text, flags=re.S | re.M)
    blocks = [re.sub(r"(^|\s)#.*$", "", b, flags=re.M) for b in blocks]
    prose = re.sub(r"^```.*?^```", "", text, flags=re.S | re.M)
    return "\n".join(blocks + re.findall(r"`([^`\n]+)`", prose))


def test_every_mcexp_command_the_readme_names_exists():
    named = set(re.findall(r"(?:^|\s)mcexp ([a-z]+)\b", code(README), flags=re.M))
    assert {"report", "replay"} <= named
    unknown = {n for n in named if n not in COMMANDS}
    assert not unknown, f"README names commands that `mcexp` lacks: {sorted(unknown)}"
    assert not re.search(r"python -m mcexp\.", README), "commands are `mcexp <command>`"


def test_make_run_and_its_output_folder_are_the_ones_the_readme_gives():
    run = _recipe("run")
    assert len(run) == 1 and run[0].startswith("$(PY) -m mcexp ")
    command = run[0].replace("$(PY)", "python")
    assert f"make run                  # {command}" in README
    task = re.search(r"\+task=(\w+)", command).group(1)
    hydra = yaml.safe_load((ROOT / "conf" / "config.yaml").read_text())["hydra"]
    sweep_dir = hydra["sweep"]["dir"].replace("${task.name}", task)
    assert f"`{sweep_dir}/`" in README and f"`{sweep_dir}/summary.csv`" in README
    assert f"mcexp report {sweep_dir} --out" in README


def test_the_first_run_names_the_folder_it_writes():
    command = "python -m mcexp +task=pih +experiment=smoke"
    assert command in README
    hydra = yaml.safe_load((ROOT / "conf" / "config.yaml").read_text())["hydra"]
    excluded = hydra["job"]["config"]["override_dirname"]["exclude_keys"]
    kept = [o for o in command.split()[3:] if o.lstrip("+").split("=")[0] not in excluded]
    run_dir = re.sub(r"\$\{jobdir:.*\}\}$", ",".join(kept), hydra["run"]["dir"])
    assert run_dir == "outputs/${task.name}/+experiment=smoke"
    assert f"`{run_dir.replace('${task.name}', 'pih')}/`" in README
    smoke = yaml.safe_load((ROOT / "conf" / "experiment" / "smoke.yaml").read_text())
    text = " ".join(README.split())
    assert (
        f"{smoke['budget']['updates']} updates of {smoke['optimizer']['popsize']} samples on "
        f"{smoke['method']['scenarios']} hole poses, a {smoke['policy']['duration']:g} s DMP) "
        f"and tests it on {smoke['eval']['trials']} held-out trials"
    ) in text


def test_the_readme_says_how_to_refresh_the_lock():
    assert "make lock" in README and "requirements.lock" in README
    assert _recipe("lock"), "the Makefile has no lock target"
