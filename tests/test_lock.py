"""requirements.lock pins what pyproject.toml asks for, within its ranges, and make installs
from it."""

import os
import re
import subprocess
import sys
import tomllib
from importlib import metadata
from pathlib import Path

import pytest
from packaging.requirements import Requirement
from packaging.utils import canonicalize_name
from packaging.version import Version

ROOT = Path(__file__).resolve().parents[1]
PROJECT = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
# The extras `make install` and `make lab` install, all constrained by the one lock.
EXTRAS = ("dev", "pipeline", "book", "rl", "notebook", "drake")


def read_lock(text: str) -> dict[str, Version]:
    """``name == version`` of every package a pip constraints file pins; a line that is
    neither a comment nor such a pin is an error."""
    pins: dict[str, Version] = {}
    for number, line in enumerate(text.splitlines(), 1):
        line = line.split("#", 1)[0].strip()
        if not line:
            continue
        match = re.fullmatch(r"([A-Za-z0-9][A-Za-z0-9._-]*)==([^\s;]+)", line)
        assert match, f"requirements.lock line {number} is not a pin: {line!r}"
        name = canonicalize_name(match.group(1))
        assert name not in pins, f"{name} is pinned twice"
        pins[name] = Version(match.group(2))
    return pins


LOCK = read_lock((ROOT / "requirements.lock").read_text())


def direct_requirements() -> list[Requirement]:
    names = list(PROJECT["dependencies"])
    for extra in EXTRAS:
        names += PROJECT["optional-dependencies"][extra]
    return [Requirement(r) for r in names]


def test_read_lock_takes_pins_and_refuses_ranges():
    assert read_lock("# made by make lock\nDm_Control==1.0.53  # via mcexp\n\n") == {
        "dm-control": Version("1.0.53")
    }
    try:
        read_lock("numpy>=2\n")
    except AssertionError as err:
        assert "line 1 is not a pin" in str(err)
    else:
        raise AssertionError("a range was taken for a pin")


def test_the_lock_pins_every_direct_dependency_within_its_range():
    requirements = direct_requirements()
    assert {"mujoco", "dm-control", "numpy", "pytest-cov"} <= {
        canonicalize_name(r.name) for r in requirements
    }
    for requirement in requirements:
        name = canonicalize_name(requirement.name)
        assert name in LOCK, f"requirements.lock does not pin {name}"
        assert requirement.specifier.contains(LOCK[name], prereleases=True), (
            f"{name}=={LOCK[name]} is outside pyproject.toml's {requirement.specifier}"
        )


def test_the_lock_is_closed_over_what_its_installed_packages_require():
    if Version(metadata.version("mujoco")) != LOCK["mujoco"]:
        pytest.skip("this environment was not installed from requirements.lock")
    checked = 0
    for dist in metadata.distributions():
        name = canonicalize_name(dist.metadata["Name"])
        if LOCK.get(name) != Version(dist.version):
            continue  # not installed from the lock (or not at all): nothing to read
        for line in dist.requires or []:
            requirement = Requirement(line)
            if requirement.marker and not requirement.marker.evaluate({"extra": ""}):
                continue  # an extra of that package, or another platform's
            needed = canonicalize_name(requirement.name)
            assert needed in LOCK, f"{name} needs {needed}, which the lock does not pin"
            assert requirement.specifier.contains(LOCK[needed], prereleases=True), (
                f"{name} needs {requirement}; the lock pins {needed}=={LOCK[needed]}"
            )
        checked += 1
    assert checked >= len(PROJECT["dependencies"])


def test_make_installs_from_the_lock_and_says_how_to_refresh_it():
    make = (ROOT / "Makefile").read_text()
    for name in ("BASE_STAMP", "RL_STAMP"):  # the default install and RL=1's
        stamp = re.search(rf"^\$\({name}\): (.*)$", make, flags=re.M).group(1)
        assert "$(LOCK)" in stamp.split("|")[0] and "LOCK := requirements.lock" in make
    installs = re.findall(r"^\t(.*)pip install --quiet (.*)$", make, flags=re.M)
    project = [(tool, i) for tool, i in installs if "-e '." in i]
    # uv into the venv's python, every project install constrained by the lock; nothing is
    # compiled ahead, and the Makefile's commands may write bytecode caches (each module is
    # compiled once, by the first process that imports it, even where the caller's
    # environment sets PYTHONDONTWRITEBYTECODE)
    assert project and all(t == "$(UV) " for t, _ in project), project
    start = "--python $(PY) -c $(LOCK) "
    assert all(i.startswith(start) for _, i in project), project
    assert re.search(r"^unexport PYTHONDONTWRITEBYTECODE$", make, flags=re.M)
    assert "$(UV): | $(PY)" in make and "pip install --quiet 'uv>=" in make
    assert "-c $(LOCK) -e '.[dev,pipeline,book]'" in make  # no PyTorch by default
    assert "-c $(LOCK) -e '.[dev,pipeline,book,rl]'" in make
    assert re.search(r"^lock: ", make, flags=re.M) and "$(UV) pip compile pyproject.toml" in make
    for extra in EXTRAS:
        assert f"--extra {extra}" in make, extra


def test_make_lets_python_write_bytecode_where_the_caller_forbids_it():
    """A recipe's Python writes its bytecode caches even under PYTHONDONTWRITEBYTECODE=1, so
    no process of make's compiles SciPy and pandas again (the install compiles nothing)."""
    probe = f'probe: ; @{sys.executable} -c "import sys; print(sys.dont_write_bytecode)"'
    env = {**os.environ, "PYTHONDONTWRITEBYTECODE": "1"}
    proc = subprocess.run(
        ["make", "-s", "-f", "Makefile", "--eval", probe, "probe"],
        cwd=ROOT,
        env=env,
        text=True,
        capture_output=True,
        timeout=60,
        check=False,
    )
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.split() == ["False"]
