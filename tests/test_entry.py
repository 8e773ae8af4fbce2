"""The package's entry points as a user calls them."""

import subprocess
import sys


def test_main_job_says_it_is_not_built_yet_and_fails():
    proc = subprocess.run(
        [sys.executable, "-m", "mcexp", "+task=mmpih", "-m"],
        capture_output=True,
        text=True,
        check=False,
    )
    assert proc.returncode == 2
    assert "comes with the Hydra app" in proc.stderr
    assert "+task=mmpih -m" in proc.stderr
