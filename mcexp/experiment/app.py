"""The Hydra app behind ``python -m mcexp``.

Before Hydra launches anything, :func:`precheck` composes the config of every job the command
line asks for (the task's own sweep included under ``-m``) and validates it, so a bad value
stops the command with exit status 2 and one line naming the key, the value and what is
accepted, before any simulation and without a traceback.
"""

from __future__ import annotations

import itertools
import logging
import os
import re
import sys
from pathlib import Path

import hydra
from hydra import compose, initialize_config_dir
from hydra.core.hydra_config import HydraConfig
from hydra.core.override_parser.overrides_parser import OverridesParser
from hydra.errors import HydraException
from hydra.types import RunMode
from omegaconf import DictConfig, OmegaConf
from omegaconf.errors import MissingMandatoryValue, OmegaConfBaseException

from mcexp.experiment.config import CONF_DIR, ConfigError, register, validate
from mcexp.experiment.jobfolder import unwritable

__all__ = ["main", "plan", "precheck"]

_NO_JOB = {
    "--help",
    "-h",
    "--hydra-help",
    "--info",
    "-i",
    "--cfg",
    "-c",
    "--version",
    "--shell-completion",
    "-sc",
    "--resolve",
    "--package",
    "-p",
}
_MAX_CHECKED = 512

register()


def _one_line(text: str) -> str:
    return re.sub(r"\s+", " ", str(text)).strip()


def _explain(err: Exception) -> str:
    """One line from a composition or validation error."""
    cause = err
    while cause.__cause__ is not None and not isinstance(cause, OmegaConfBaseException):
        cause = cause.__cause__
    if isinstance(cause, MissingMandatoryValue) and "task" in _one_line(cause):
        return "no task chosen: add +task=pih, +task=mmpih or +task=thin"
    if isinstance(cause, OmegaConfBaseException) and getattr(cause, "full_key", None):
        msg = _one_line(getattr(cause, "msg", cause)).split(" full_key:")[0]
        return f"{cause.full_key}: {msg}"
    msg = _one_line(err)
    missing = re.search(
        r"Could not find '([\w/]+)/([\w.-]+)'.*?Available options in '[\w/]+': "
        r"(.*?)(?: Config search path|$)",
        msg,
    )
    if missing:
        group, name, options = missing.groups()
        return f"unknown {group} {name!r}; accepted: {', '.join(options.split())}"
    return msg


def _split_args(argv: list[str]) -> tuple[list[str], bool, str | None, bool]:
    """(overrides, multirun, extra config dir, runs a job) from Hydra's command line."""
    overrides, multirun, config_dir, runs = [], False, None, True
    it = iter(argv)
    for arg in it:
        if arg in ("-m", "--multirun"):
            multirun = True
        elif arg in ("-cd", "--config-dir"):
            config_dir = next(it, None)
        elif arg.startswith("--config-dir="):
            config_dir = arg.split("=", 1)[1]
        elif arg in ("-cn", "--config-name", "-cp", "--config-path") or arg.startswith(
            ("--config-name=", "--config-path=")
        ):
            runs = False  # another app config: leave the checking to Hydra
            if "=" not in arg:
                next(it, None)
        elif arg.split("=")[0] in _NO_JOB:
            runs = False
        elif not arg.startswith("-"):
            overrides.append(arg)
    return overrides, multirun, config_dir, runs


def _compose(overrides: list[str], config_dir: str | None) -> DictConfig:
    extra = [f"hydra.searchpath=[file://{Path(config_dir).resolve()}]"] if config_dir else []
    with initialize_config_dir(config_dir=str(CONF_DIR), version_base="1.3"):
        return compose("config", overrides=overrides + extra, return_hydra_config=True)


def _check_writable(cfg: DictConfig, key: str) -> None:
    """Refuse an output folder that cannot be written, before anything runs (where the path
    depends on the job: its fixed leading part)."""
    raw = str(OmegaConf.select(cfg, key, throw_on_resolution_failure=False) or "")
    if "${" in raw or not raw:
        unresolved = OmegaConf.to_container(cfg, resolve=False)
        for part in key.split("."):
            unresolved = unresolved[part]
        raw = str(unresolved)
    why = unwritable(raw.split("${")[0] or ".")
    if why:
        raise ConfigError(f"{key}={raw}: {why}; accepted: a folder you can create and write to")


def precheck(argv: list[str]) -> int:
    """Compose and validate every job of the command line; returns how many were checked.

    Raises ConfigError with a one-line message for the first bad one.
    """
    return plan(argv)[0]


def plan(argv: list[str]) -> tuple[int, list[str]]:
    """:func:`precheck`'s work: ``(jobs checked, the override keys that vary within the
    sweep)``."""
    overrides, multirun, config_dir, runs = _split_args(argv)
    if not runs:
        return 0, []
    try:
        parsed = OverridesParser.create().parse_overrides(overrides)
    except HydraException as err:
        raise ConfigError(_explain(err)) from None
    fixed = [o.input_line for o in parsed if not o.is_sweep_override()]
    sweeps = {
        o.get_key_element(): list(o.sweep_string_iterator())
        for o in parsed
        if o.is_sweep_override()
    }
    if sweeps and not multirun:
        key = next(iter(sweeps))
        raise ConfigError(f"{key}: several values {sweeps[key]} need -m (multirun)")
    first = fixed + [f"{k}={v[0]}" for k, v in sweeps.items()]
    try:
        cfg = _compose(first, config_dir)
        if multirun:
            declared = OmegaConf.to_container(cfg.hydra.sweeper.params) or {}
            for key, values in declared.items():
                if key not in sweeps and not any(
                    f.split("=")[0].lstrip("+~") == key for f in fixed
                ):
                    (ov,) = OverridesParser.create().parse_overrides([f"{key}={values}"])
                    sweeps[key] = (
                        list(ov.sweep_string_iterator()) if ov.is_sweep_override() else [ov.value()]
                    )
    except Exception as err:  # YAML syntax errors and the like get one line too
        raise ConfigError(_explain(err)) from None
    _check_writable(cfg, "hydra.sweep.dir" if multirun else "hydra.run.dir")
    combos = itertools.islice(itertools.product(*sweeps.values()), _MAX_CHECKED)
    checked = 0
    for combo in combos:
        job = fixed + [f"{k}={v}" for k, v in zip(sweeps, combo, strict=True)]
        try:
            job_cfg = cfg if checked == 0 and not sweeps else _compose(job, config_dir)
            validate(job_cfg)
        except (HydraException, OmegaConfBaseException) as err:
            raise ConfigError(_explain(err)) from None
        except ConfigError as err:
            context = ", ".join(f"{k}={v}" for k, v in zip(sweeps, combo, strict=True))
            raise ConfigError(f"{err}" + (f" (in the job {context})" if context else "")) from None
        checked += 1
    varying = [k for k, values in sweeps.items() if len(set(map(str, values))) > 1]
    return checked, varying


def _parallel_jobs() -> int:
    """How many jobs of this sweep run side by side on this machine (for thread sharing)."""
    hc = HydraConfig.get()
    if hc.mode != RunMode.MULTIRUN:
        return 1
    target = str(hc.launcher.get("_target_", ""))
    cores = os.cpu_count() or 1
    jobs = int(os.environ.get("MCEXP_SWEEP_JOBS", cores))  # set by main() from the precheck
    if "joblib" in target:
        n = hc.launcher.get("n_jobs", -1) or -1
        return max(1, min(cores if n < 0 else int(n), cores, jobs))
    if "submitit" in target and "Local" in target:  # local jobs share this machine
        return max(1, min(jobs, cores // int(hc.launcher.get("cpus_per_task") or 1)))
    return 1  # a cluster job owns its allocation (sched_getaffinity shows it)


@hydra.main(config_path=str(CONF_DIR), config_name="config", version_base="1.3")
def hydra_main(cfg: DictConfig) -> float:
    """One job: train, evaluate, write the job folder (Hydra's output dir)."""
    from mcexp.experiment.job import run_job

    logging.getLogger("mcexp").setLevel(logging.INFO)
    hc = HydraConfig.get()
    out = Path(hc.runtime.output_dir)
    # in a sweep the sweep's bar (mcexp.experiment.sweeplog) is the one progress bar
    progress = False if hc.mode == RunMode.MULTIRUN else None
    metrics = run_job(cfg, out, parallel_jobs=_parallel_jobs(), progress=progress)
    return metrics.evaluation.success / metrics.evaluation.trials


def main(argv: list[str] | None = None) -> None:
    argv = sys.argv[1:] if argv is None else argv
    try:
        jobs, varying = plan(argv)
    except ConfigError as err:
        print(f"mcexp: error: {err}", file=sys.stderr)
        sys.exit(2)
    os.environ["MCEXP_SWEEP_JOBS"] = str(max(1, jobs))
    os.environ["MCEXP_SWEEP_KEYS"] = ",".join(varying)  # names the jobs' log lines
    # Hydra's parser takes -m only before or after all overrides; accept it anywhere.
    flags = [a for a in argv if a in ("-m", "--multirun")]
    sys.argv = [sys.argv[0], *[a for a in argv if a not in flags], *flags[:1]]
    hydra_main()
