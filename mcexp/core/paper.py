"""The paper's numbers that the experiments are compared with, declared once.

Table I (Section V-D): successes of 20 for the base DMP and the robust DMP, per (task,
chamfer-to-peg ratio).  The Table I rows of the task sweeps (``conf/task/*.yaml``), the probe,
the sensitivity study and the report all come from here or are tested against it.
"""

from __future__ import annotations

__all__ = [
    "FRICTION_CLAIM",
    "METHODS",
    "STABILITY_CLAIM",
    "TABLE1",
    "TABLE1_REAL",
    "TABLE1_ROWS",
    "successes",
]

TABLE1: dict[tuple[str, float], tuple[int, int]] = {
    ("pih", 0.385): (12, 17),
    ("pih", 0.256): (9, 17),
    ("pih", 0.128): (6, 17),
    ("mmpih", 0.192): (8, 18),
    ("mmpih", 0.128): (5, 16),
}
"""Simulation rows: (task, chamfer ratio) → (base, robust) successes of 20."""

TABLE1_REAL: dict[tuple[str, float], tuple[int, int]] = {
    ("pih", 0.128): (2, 18),
    ("mmpih", 0.192): (7, 17),
    ("mmpih", 0.128): (1, 16),
}
"""Real-world rows (two 2-DOF HEBI linkages): (task, chamfer ratio) → (base, robust)."""

TABLE1_ROWS: tuple[tuple[str, float], ...] = tuple(TABLE1)
"""The (task, chamfer ratio) rows in the paper's order."""

METHODS = ("base", "robust")
"""The methods of a Table I row, in the order of its counts."""


def successes(task: str, ratio: float, method: str, table=TABLE1) -> int | None:
    """The paper's successes of 20 for ``method`` on the (task, chamfer ratio) row of
    ``table`` (``TABLE1`` or ``TABLE1_REAL``); None where the paper has no such number."""
    counts = table.get((task, round(float(ratio), 3)))
    if counts is None or method not in METHODS:
        return None
    return counts[METHODS.index(method)]


FRICTION_CLAIM = (
    "the paper (Fig. compare friction, right): DMP_0.05 squeezes harder than DMP_0.6;"
    " cross-tested, only DMP_0.6 at low friction fails"
)
"""What the paper reports of the friction study (Sections V-A and V-B); it gives no forces."""

STABILITY_CLAIM = (
    "the paper (Fig. unstable): DMP_unst's controls cross and the peg rotates; DMP_st's do not"
)
"""What the paper reports of the stability study (Section V-C)."""
