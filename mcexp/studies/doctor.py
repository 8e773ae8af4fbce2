"""``mcexp doctor``: whether this machine and install compute the recorded results' bits.

A training amplifies a difference in the last bit of a float into another policy (the robust
DMP trained on the same scenarios inserted 14 and 18 of the same 20 held-out trials with two
processors' kernels), so before a long run it is worth knowing what would make this machine's
job folders differ from the committed ones. It prints, one line each:

- Python's version and the processor (model name, and its x86-64 level: ``v3`` has AVX2 and
  FMA, ``v4`` AVX-512 too; :func:`x86_level`);
- every installed package that ``requirements.lock`` pins, against its pin: those off it are
  named with both versions; those the lock pins and this install lacks (the extras' packages)
  are counted, not listed (:func:`against_lock`);
- whether this process computes with the pinned kernels of NumPy and OpenBLAS
  (:func:`mcexp.kernels`), with which every DMP job gives the committed job folders byte for
  byte on any x86-64 processor with AVX2;
- PyTorch (the rl extra), where installed: the kernels it dispatches to, which nothing pins,
  so that PPO's jobs give the committed folders on the kind of processor they ran on (an AMD
  EPYC, x86-64-v3, where PyTorch chooses AVX2): its kernels and MKL's matrix products are each
  chosen for the processor, and holding MKL to one path (``MKL_CBWR``) changes the bits even
  there, so no setting of these is known to carry them to another kind (``--train`` measures);
- ``MUJOCO_GL``, the backend that renders videos.

With ``--train [JOB ...]`` it also measures instead of inferring: it trains the start of each
committed job again, in a temporary folder, by the job's own path (its ``config.yaml`` through
:func:`~mcexp.experiment.job.run_job`, the budget cut to the first two updates of a DMP job, to
the first tenth of a PPO job's, whose first curve point is that budget's end), and compares
the learning curve's rows with the committed ones, every column to the last bit
(:func:`retrain`). A JOB may be a sweep's folder (or any folder of them): every job below it
that trains is retrained. With no JOB it takes a robust DMP job of Table I and, where PyTorch is
installed, the PPO job of the same row and seed (:data:`TRAIN_DEFAULTS`): about 10 s and
90 s on a 2-core VM.

The last line is one JSON object. The exit status is 1 where something would change the DMP's
bits (a package off its pin, kernels not pinned) or a retrained job differs from its committed
curve, else 0, so a script can stop before a run.
"""

from __future__ import annotations

import argparse
import importlib.util
import json
import os
import platform
import re
import sys
import tempfile
import time
from importlib import metadata
from pathlib import Path

from omegaconf import open_dict
from tqdm import tqdm

import mcexp
from mcexp.experiment.config import UNTRAINED
from mcexp.experiment.jobfolder import find_jobs, read_config, read_curve
from mcexp.experiment.provenance import ROOT

__all__ = [
    "TRAIN_DEFAULTS",
    "X86_V3",
    "X86_V4",
    "against_lock",
    "diagnose",
    "main",
    "read_lock",
    "retrain",
    "x86_level",
]

TRAIN_DEFAULTS = (
    Path("pih/method=robust,seed=0,task.chamfer_ratio=0.128"),
    Path("pih_rl/method=ppo,seed=0,study=baselines,task.chamfer_ratio=0.128"),
)
"""The jobs ``--train`` retrains by default, under the checkout's ``results/``: Table I's robust
DMP on pih 0.128 seed 0, and PPO on the same row and seed (where PyTorch is installed)."""

X86_V3 = frozenset({"avx", "avx2", "bmi1", "bmi2", "f16c", "fma", "movbe", "xsave"})
"""The ``/proc/cpuinfo`` flags of x86-64-v3 (the psABI's level; its LZCNT is ``abm`` there)."""
X86_V4 = X86_V3 | {"avx512f", "avx512bw", "avx512cd", "avx512dq", "avx512vl"}
"""x86-64-v4: v3 and the five AVX-512 subsets the psABI's level names."""

_PIN = re.compile(r"^([A-Za-z0-9][A-Za-z0-9._-]*)==([^\s;#]+)")


def _normal(name: str) -> str:
    """A distribution's name as PEP 503 compares names."""
    return re.sub(r"[-_.]+", "-", name).lower()


def x86_level(flags) -> str | None:
    """``"v4"``, ``"v3"`` or ``"v2 or lower"`` for an x86-64 processor's flags; None for
    none (not x86-64, or no ``/proc/cpuinfo``)."""
    flags = frozenset(flags)
    if not flags:
        return None
    if X86_V4 <= flags:
        return "v4"
    if X86_V3 <= flags:
        return "v3"
    return "v2 or lower"


def _model_name() -> str:
    """The processor's model name (``/proc/cpuinfo``), else what the platform says."""
    try:
        with open("/proc/cpuinfo", encoding="ascii", errors="replace") as f:
            for line in f:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def read_lock(path: Path) -> dict[str, str]:
    """``requirements.lock``'s pins, name (PEP 503) to version; a one-line ``ValueError`` for
    a line that pins nothing readable."""
    pins = {}
    for number, line in enumerate(path.read_text().splitlines(), start=1):
        text = line.strip()
        if not text or text.startswith(("#", "-")):
            continue
        found = _PIN.match(text)
        if found is None:
            raise ValueError(f"{path}:{number}: not a pin (name==version): {text[:60]!r}")
        pins[_normal(found.group(1))] = found.group(2)
    if not pins:
        raise ValueError(f"{path}: no pins (name==version lines)")
    return pins


def _installed() -> dict[str, str]:
    """Every distribution of this environment, name (PEP 503) to version."""
    out = {}
    for dist in metadata.distributions():
        name = dist.metadata["Name"]
        if name:
            out.setdefault(_normal(name), dist.version)
    return out


def against_lock(pins: dict[str, str], installed: dict[str, str]) -> dict:
    """The installed packages against the lock's ``pins``: ``off`` (name: [installed, pinned])
    for each one at another version, ``at_pin`` and ``absent`` counts (pinned, not
    installed); packages the lock does not name are not compared."""
    off = {
        name: [installed[name], version]
        for name, version in sorted(pins.items())
        if name in installed and installed[name] != version
    }
    present = sum(name in installed for name in pins)
    return {"at_pin": present - len(off), "off": off, "absent": len(pins) - present}


def _torch() -> dict | None:
    """PyTorch's version and the CPU kernels it dispatches to (None where not installed)."""
    if importlib.util.find_spec("torch") is None:
        return None
    import torch

    return {"version": torch.__version__, "cpu_capability": torch.backends.cpu.get_cpu_capability()}


def diagnose(lock: Path | None = None) -> dict:
    """Everything :mod:`mcexp.studies.doctor` reports, as one dict (``ok``: nothing found
    that changes the DMP's bits)."""
    lock = ROOT / "requirements.lock" if lock is None else lock
    packages = against_lock(read_lock(lock), _installed()) if lock.is_file() else None
    kernels = mcexp.kernels()
    result = {
        "python": platform.python_version(),
        "processor": _model_name(),
        "x86_64_level": x86_level(mcexp._cpu_flags()),
        "lock": str(lock),
        "packages": packages,
        "kernels": kernels,
        "torch": _torch(),
        "mujoco_gl": os.environ.get("MUJOCO_GL"),
    }
    result["ok"] = bool(kernels["pinned"] and packages is not None and not packages["off"])
    return result


def _plain(value) -> str:
    """A cell as Python writes it: a float to its last digit (``repr``), NumPy's scalars too."""
    return repr(value.item() if hasattr(value, "item") else value)


def _first_difference(found, committed) -> str | None:
    """The first cell, row by row and column by column, where two learning curves differ
    (exactly: a float to its last bit), as ``update U, COLUMN: FOUND against COMMITTED``."""
    if list(found.columns) != list(committed.columns) or len(found) != len(committed):
        return f"columns or rows differ: {list(found.columns)} against {list(committed.columns)}"
    for i in range(len(committed)):
        for column in committed.columns:
            a, b = found[column].iloc[i], committed[column].iloc[i]
            if not (a == b or (a != a and b != b)):  # NaN equals NaN here
                update = committed["update"].iloc[i]
                return f"update {update}, {column}: {_plain(a)} against {_plain(b)}"
    return None


def _cannot_retrain(method: str) -> str | None:
    """Why a job of ``method`` cannot be retrained here (None where it can): a method that
    trains nothing, or PPO without PyTorch."""
    if method in UNTRAINED:
        return f"method={method} trains nothing (a DMP or PPO job)"
    if method == "ppo" and importlib.util.find_spec("torch") is None:
        return "a PPO job needs the rl extra (make install RL=1)"
    return None


def retrain(job: Path, updates: int = 2) -> dict:
    """The start of the committed job ``job`` trained again, as its own path trains it, and
    compared with its ``curve.csv``.

    The job's ``config.yaml`` runs through :func:`~mcexp.experiment.job.run_job` into a
    temporary folder with a cut budget: a DMP job's first ``updates`` updates (its training
    runs them as it ran its first ones: nothing before the budget's end depends on it), a PPO
    job's first tenth (``rl.budget`` over ``rl.curve_points``, in one curve point: a budget's
    first part is the whole of a smaller budget's training). Returns ``job``, ``method``,
    ``rows`` compared, PPO's ``curve_points`` (the budget's share retrained is one over it),
    ``same`` and, where not, ``difference`` (:func:`_first_difference`),
    and ``wall_s``. A method that trains nothing, or PPO without PyTorch, is refused
    (``ValueError``, one line).
    """
    from mcexp.experiment.job import run_job

    cfg = read_config(job)
    committed = read_curve(job)
    method = str(cfg.method.name)
    refusal = _cannot_retrain(method)
    if refusal is not None:
        raise ValueError(f"--train {job}: {refusal}")
    with open_dict(cfg):
        if method == "ppo":
            points = int(cfg.rl.curve_points)
            cfg.rl.budget = cfg.rl.budget / points
            cfg.rl.curve_points = rows = 1
        else:
            rows, points = min(updates, len(committed)), None
            cfg.budget.updates = rows
    started = time.perf_counter()
    with tempfile.TemporaryDirectory(prefix="mcexp-doctor-") as out:
        run_job(cfg, out, progress=False)
        found = read_curve(out).head(rows).reset_index(drop=True)
    difference = _first_difference(found, committed.head(rows).reset_index(drop=True))
    return {
        "job": str(job),
        "method": method,
        "rows": rows,
        "curve_points": points,
        "same": difference is None,
        "difference": difference,
        "wall_s": round(time.perf_counter() - started, 1),
    }


def _train_lines(trained: list[dict]) -> list[str]:
    lines = []
    for t in trained:
        what = (
            f"its first curve point (1/{t['curve_points']} of its budget)"
            if t["method"] == "ppo"
            else f"its first {t['rows']} updates"
        )
        verdict = "as committed, to the last bit" if t["same"] else f"DIFFER: {t['difference']}"
        lines.append(f"train: {t['job']} ({t['method']}), {what}: {verdict} ({t['wall_s']:.0f} s)")
    return lines


def _report(r: dict) -> list[str]:
    level = r["x86_64_level"]
    lines = [
        f"python: {r['python']}",
        f"processor: {r['processor']}"
        + (
            f" (x86-64-{level})"
            if level and level.startswith("v")
            else f" ({level or 'not x86-64'})"
        ),
    ]
    p = r["packages"]
    if p is None:
        lines.append(f"packages: no lock at {r['lock']} (a checkout of the project has one)")
    else:
        lines.append(
            f"packages: {p['at_pin']} at the pins of {r['lock']}, {len(p['off'])} off them, "
            f"{p['absent']} pinned but not installed (the lock pins every extra's packages too)"
        )
        lines += [
            f"  {name} {have} (the lock pins {want})" for name, (have, want) in p["off"].items()
        ]
    k = r["kernels"]
    if k["pinned"]:
        lines.append(f"kernels: pinned ({k['why']}): DMP jobs give the committed job folders' bits")
    else:
        lines.append(
            f"kernels: NOT pinned ({k['why']}): a training may end elsewhere than the committed "
            "one (MCEXP_NATIVE_KERNELS unset, on x86-64 with AVX2, pins them)"
        )
    t = r["torch"]
    if t is None:
        lines.append("torch: not installed (PPO, the rl extra: make install RL=1)")
    else:
        lines.append(
            f"torch: {t['version']}, CPU kernels {t['cpu_capability']} (not pinned: PPO's "
            "committed jobs reproduce on their processor kind, AVX2 on an AMD EPYC; --train "
            "checks)"
        )
    lines.append(f"MUJOCO_GL: {r['mujoco_gl'] or 'unset'}")
    trained = r.get("train")
    if trained is not None:
        lines += _train_lines(trained)
        if r["train_left_out"]:
            lines.append(
                f"train: {r['train_left_out']} job(s) of the sweeps left out (a method that "
                "trains nothing, or PPO without the rl extra)"
            )
    if not r["ok"]:
        verdict = "bits may differ" if trained is None else "bits differ or may differ"
    elif trained is None:
        verdict = "the DMP's bits as committed"
    else:
        verdict = "the DMP's bits as committed, and every retrained job's"
    lines.append(f"verdict: {verdict}")
    return lines


def _train_jobs(given: list[Path] | None) -> tuple[list[Path], int] | None:
    """``--train``'s job folders and how many of a sweep's it leaves out: each JOB that is a
    job folder, each trained job under one that is a sweep (or any folder of them; those that
    train nothing, and PPO's without PyTorch, left out), else :data:`TRAIN_DEFAULTS` (the PPO
    one where PyTorch is installed); None without ``--train``. A path that is neither is a
    one-line ``ValueError``."""
    if given is None:
        return None
    if not given:
        dmp, ppo = (ROOT / "results" / job for job in TRAIN_DEFAULTS)
        return ([dmp, ppo] if importlib.util.find_spec("torch") is not None else [dmp]), 0
    jobs, left_out = [], 0
    for path in given:
        found = find_jobs([path]) if path.is_dir() else []
        if not found:
            raise ValueError(f"--train {path}: no finished job there (a job's folder or a sweep's)")
        if found == [path]:  # a job's own folder: retrain refuses one that trains nothing
            jobs.append(path)
            continue
        kept = [job for job in found if _cannot_retrain(str(read_config(job).method.name)) is None]
        jobs += kept
        left_out += len(found) - len(kept)
    return jobs, left_out


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(prog="mcexp doctor", description=__doc__.split("\n")[0])
    parser.add_argument(
        "--lock",
        type=Path,
        default=None,
        help="the lock file to compare against (default: the checkout's requirements.lock)",
    )
    parser.add_argument(
        "--train",
        nargs="*",
        type=Path,
        default=None,
        metavar="JOB",
        help="train the start of these committed job folders again and compare their curves "
        "(default: results/" + " and results/".join(map(str, TRAIN_DEFAULTS)) + ")",
    )
    args = parser.parse_args(argv)
    if args.lock is not None and not args.lock.is_file():
        parser.error(f"--lock {args.lock}: no such file (a requirements.lock of name==version)")
    try:
        chosen = _train_jobs(args.train)
        result = diagnose(args.lock)
        if chosen is not None:
            jobs, result["train_left_out"] = chosen
            bar = tqdm(jobs, desc="retrained", unit="job", leave=False, disable=None)
            result["train"] = [retrain(job) for job in bar]
            result["ok"] = result["ok"] and all(t["same"] for t in result["train"])
    except ValueError as err:
        parser.error(str(err))
    print("\n".join(_report(result)))
    print(json.dumps(result))
    sys.exit(0 if result["ok"] else 1)


if __name__ == "__main__":
    main()
