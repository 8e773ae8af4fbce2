"""The report's section "Calibration and predictions", in Markdown, and the tables it rests on.

:func:`section` writes what the calibration study chose (its ``best.json``) and each
judgement of :mod:`mcexp.analysis.predictions` (the base fit on held-out trials, base beside
the straight insertion, the paper's observations, the friction and stability studies, what
the cost prefers, the policies' strategy), one part each; a part whose jobs are missing is
left out.
"""

from __future__ import annotations

import math

import pandas as pd

from mcexp.analysis.predictions import (
    base_fit,
    cost_table,
    friction_tests,
    observations,
    stability_test,
    straight_table,
    strategy_table,
)

__all__ = ["section"]


def _fmt_p(p: float) -> str:
    """A p-value in the prose: two significant digits, ``n/a`` where there is none."""
    return "n/a" if p is None or (isinstance(p, float) and math.isnan(p)) else f"{p:.2g}"


_Part = tuple[list[str], dict[str, pd.DataFrame]]
"""A part of the report's section: its Markdown lines and its tables (name → table)."""


def _calibration_lines(calibration: dict) -> list[str]:
    """What the calibration study chose and pinned (``best.json``), and its trained check."""
    order = calibration.get("order", list(calibration["values"]))
    values = ", ".join(f"{k} = {calibration['values'][k]:g}" for k in order)
    lines = [
        f"The calibration study ({calibration['cells']} grid cells, "
        f"{calibration['trials']} pose trials of its own seed per row) chose {values}: "
        f"deviance {calibration['deviance']:.2f} of the paper's five base counts under the "
        "straight insertion (χ² 95 %, 5 df: 11.07). Pinned by the data: "
        + "; ".join(
            f"{k} {'open' if v is None else f'{v[0]:g}–{v[1]:g}'}"
            for k, v in calibration.get("pinned", {}).items()
        )
        + ".",
        "",
    ]
    trained = calibration.get("trained_base")
    if trained and not math.isnan(trained.get("deviance", math.nan)):
        lines += [
            "The trained base DMPs on the calibration's poses: deviance "
            f"{trained['deviance']:.2f} ("
            + "; ".join(
                f"{r['task']} {r['chamfer_ratio']:g} {r['successes']}/{r['trials']}"
                for r in trained["rows"]
            )
            + ").",
            "",
        ]
    return lines


def _base_fit_part(t1: pd.DataFrame) -> _Part:
    """Table I's base rows against the paper's (:func:`~mcexp.analysis.predictions.base_fit`)."""
    if not len(t1):
        return [], {}
    fit = base_fit(t1)
    lines = [
        f"- {'met' if fit['met'] else 'NOT met'}: Table I's base rows (held-out trials) "
        f"consistent with the paper, every Fisher p >= 0.05 and deviance "
        f"{fit['deviance']:.2f} <= 11.07 ("
        + "; ".join(
            f"{r['row']} {r['base']}/{r['trials']} vs {r['paper']}/20, p = {r['fisher_p']:.2g}"
            for r in fit["rows"]
        )
        + ")",
        "",
    ]
    return lines, {"base_fit": pd.DataFrame(fit["rows"])}


def _straight_part(df: pd.DataFrame) -> _Part:
    """Base beside the untrained straight insertion
    (:func:`~mcexp.analysis.predictions.straight_table`)."""
    straight = straight_table(df)
    if straight.empty:
        return [], {}
    lines = ["### Base beside the untrained straight insertion", ""]
    lines += [
        f"- {r.task} {r.chamfer_ratio:g}: straight {r.straight}/{r.trials}, base "
        f"{r.base}/{r.trials} (training won {r.b}, lost {r.c}, p = {_fmt_p(r.p)}; "
        f"{100 * r.decided_by_training:+.0f} points of the rate decided by training)"
        for r in straight.itertuples()
    ]
    return [*lines, ""], {"straight": straight}


def _observations_part(t1: pd.DataFrame, proxy: pd.DataFrame | None) -> _Part:
    """The paper's four observations, as predictions
    (:func:`~mcexp.analysis.predictions.observations`)."""
    obs = observations(t1, proxy) if len(t1) else []
    if not obs:
        return [], {}
    lines = ["### The paper's observations, as predictions", ""]
    lines += [
        f"- {o['verdict']}: {o['claim']}: {o['measured']} ({o['test']}, p = {_fmt_p(o['p'])})"
        for o in obs
    ]
    return [*lines, ""], {"observations": pd.DataFrame(obs)}


def _friction_part(df: pd.DataFrame) -> _Part:
    """The friction study, tested (:func:`~mcexp.analysis.predictions.friction_tests`)."""
    friction = friction_tests(df)
    if not friction:
        return [], {}
    lines = ["### Friction study, tested", ""]
    for world in (0.05, 0.6):
        sq = friction.get(f"squeeze_world_{world:g}")
        if sq:
            lines.append(
                f"- {'holds' if sq['holds'] else 'does NOT hold'}: DMP_0.05 squeezes harder "
                f"than DMP_0.6 (world μ = {world:g}): {sq['DMP_0.05']:.1f} N against "
                f"{sq['DMP_0.6']:.1f} N, paired Wilcoxon p = {_fmt_p(sq['p'])}"
            )
    cross = friction.get("cross_low")
    if cross:
        lines.append(
            f"- {'holds' if cross['holds'] else 'does NOT hold'}: DMP_0.6 fails on the "
            f"low-friction surface where DMP_0.05 succeeds: at μ = 0.05 DMP_0.6 "
            f"{cross['DMP_0.6']}/{cross['trials']} against DMP_0.05 "
            f"{cross['DMP_0.05']}/{cross['trials']} (b:c {cross['b']}:{cross['c']}, exact "
            f"McNemar p = {_fmt_p(cross['p'])})"
        )
    return [*lines, ""], {"friction_tests": pd.DataFrame(friction["cells"])}


def _stability_part(df: pd.DataFrame) -> _Part:
    """The stability study, tested (:func:`~mcexp.analysis.predictions.stability_test`)."""
    stab = stability_test(df)
    if not stab:
        return [], {}
    crosses = stab["crossed_unst"] > stab["crossed_st"]
    lines = [
        "### Stability study, tested",
        "",
        f"- {'holds' if crosses else 'does NOT hold'}: without the stability cost the "
        f"controls cross: DMP_unst for {100 * stab['crossed_unst']:.1f} % of the time, "
        f"DMP_st for {100 * stab['crossed_st']:.1f} %",
        f"- {'holds' if stab['holds'] else 'does NOT hold'}: ... and at least as many "
        f"insertions succeed with it: DMP_st {stab['DMP_st']}/{stab['trials']}, DMP_unst "
        f"{stab['DMP_unst']}/{stab['trials']} (b:c {stab['b']}:{stab['c']}, exact McNemar "
        f"p = {_fmt_p(stab['p'])})",
        "",
    ]
    return lines, {}


def _cost_part(df: pd.DataFrame) -> _Part:
    """What the cost prefers (:func:`~mcexp.analysis.predictions.cost_table`)."""
    costs = cost_table(df)
    if costs.empty or not costs["robust_J"].notna().any():
        return [], {}
    lines = ["### What the cost prefers (J, Eq. J_i)", ""]
    lines += [
        f"- {r.task} {r.chamfer_ratio:g}: a trial that inserts costs {r.success_J:.0f}, one "
        f"that fails {r.failure_J:.0f}; the paper's robust count would cost "
        f"{r.paper_robust_J:.0f} on average; the robust trainings returned {r.robust_J:.0f} "
        f"from the straight insertion's {r.straight_J:.0f}"
        for r in costs.itertuples()
    ]
    return [*lines, ""], {"cost": costs}


def _strategy_part(df: pd.DataFrame, before: pd.DataFrame | None) -> _Part:
    """What the policies do (:func:`~mcexp.analysis.predictions.strategy_table`), after the
    calibration and before it (``before``: jobs of the uncalibrated scene)."""
    after = strategy_table(df)
    if after.empty:
        return [], {}
    frames = [after.assign(scene="calibrated")]
    if before is not None and not before.empty:
        frames.append(strategy_table(before).assign(scene="uncalibrated"))
    strategy = pd.concat(frames, ignore_index=True)
    lines = ["### What the policies do (largest rotation, tilt on meeting the fixture)", ""]
    lines += [
        f"- {r.scene}, {r.task} {r.chamfer_ratio:g} {r.method}: rotates up to "
        f"{r.max_rotation_deg:.0f}°, meets the fixture tilted {r.entry_tilt_deg:.1f}° "
        f"({'corner first' if r.corner_first is True else 'square'})"
        for r in strategy.itertuples()
    ]
    return [*lines, ""], {"strategy": strategy}


def section(
    df: pd.DataFrame,
    t1: pd.DataFrame,
    proxy: pd.DataFrame | None = None,
    calibration: dict | None = None,
    before: pd.DataFrame | None = None,
) -> _Part:
    """The report's lines on the calibration and the predictions, and the tables to write
    (name → table): the base fit, the straight insertion, the observations, the friction
    tests and the strategy before (``before``: jobs of the uncalibrated scene) and after."""
    lines, tables = ["## Calibration and predictions", ""], {}
    if calibration:
        lines += _calibration_lines(calibration)
    parts = (
        _base_fit_part(t1),
        _straight_part(df),
        _observations_part(t1, proxy),
        _friction_part(df),
        _stability_part(df),
        _cost_part(df),
        _strategy_part(df, before),
    )
    for part_lines, part_tables in parts:
        lines += part_lines
        tables.update(part_tables)
    return lines, tables
