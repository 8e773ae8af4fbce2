"""Every figure of the report, as PNG and SVG, with units, legends and the paper's symbols.

One module per family of figures: :mod:`.training` (learning curves), :mod:`.mechanics` (the
friction region, squeeze forces, control paths), :mod:`.success` (held-out trials, success
maps, Table I per seed), :mod:`.sensitivity` (the probe's heat maps), :mod:`.reality_gap`
(the proxy's ranges one at a time) and :mod:`.calibration` (deviance profiles and surface).
Their functions take plain data (arrays, DataFrames, trajectories) and return a matplotlib
Figure; this package's :func:`save` writes it and :func:`stamp` says what made it.  Importing
any of them sets the figures' common style.  Nothing here simulates or reads job folders.
The backend is left to matplotlib (a file backend on a headless machine, inline in a
notebook).
"""

from __future__ import annotations

import textwrap
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import matplotlib.pyplot as plt
from matplotlib.transforms import Bbox

__all__ = ["save", "signed", "stamp", "stamping"]

_SOURCES: list[str] = []
"""The lines :func:`stamping` holds, innermost last."""

plt.rcParams.update(
    {
        "figure.dpi": 110,
        "savefig.dpi": 150,
        "font.size": 10,
        "axes.grid": True,
        "grid.alpha": 0.3,
        "svg.hashsalt": "mcexp",
    }
)


@contextmanager
def stamping(text: str) -> Iterator[None]:
    """Inside the block, :func:`save` stamps every figure with ``text`` (what made it: see
    :func:`mcexp.experiment.provenance.made_by`) before writing it."""
    _SOURCES.append(text)
    try:
        yield
    finally:
        _SOURCES.pop()


def save(fig, stem: str | Path) -> list[Path]:
    """Write ``stem.png`` and ``stem.svg`` (stamped inside :func:`stamping`); close the
    figure."""
    stem = Path(stem)
    stem.parent.mkdir(parents=True, exist_ok=True)
    paths = [stem.parent / f"{stem.name}.png", stem.parent / f"{stem.name}.svg"]
    # the tight box measured once, on the PNG's renderer, for the stamp and both files: what
    # savefig's "tight" does, less a draw per file (0.38 s a learning curve against 0.29 s)
    fig.set_dpi(plt.rcParams["savefig.dpi"])
    renderer = fig.canvas.get_renderer()
    box = fig.get_tightbbox(renderer)
    if _SOURCES and not _stamped(fig):
        text = _stamp(fig, _SOURCES[-1], box)
        inches = text.get_window_extent(renderer).transformed(fig.dpi_scale_trans.inverted())
        box = Bbox.union([box, inches])
    box = box.padded(plt.rcParams["savefig.pad_inches"])
    for path in paths:
        fig.savefig(
            path, bbox_inches=box, metadata={"Date": None} if path.suffix == ".svg" else None
        )
    plt.close(fig)
    return paths


STAMP_FONTSIZE = 6.5
"""Points: the stamp's size, small beside the figure's own text."""


def _stamped(fig) -> bool:
    return any(getattr(t, "_mcexp_stamp", False) for t in fig.texts)


def _stamp(fig, text: str, box):
    """The stamp under ``box`` (what is drawn, in inches); returns its Text."""
    # below everything already drawn (a legend under the axes included)
    bottom = box.y0 / fig.get_figheight()
    # a character of the font is at most about 0.62 em wide (DejaVu Sans, digits included)
    per_line = max(20, int(box.width * 72 / (0.62 * STAMP_FONTSIZE)))
    lines = textwrap.fill(text, per_line, break_long_words=True, break_on_hyphens=False)
    left = max(box.x0 / fig.get_figwidth(), 0.0)
    label = fig.text(
        left, min(bottom, 0.0) - 0.02, lines, fontsize=STAMP_FONTSIZE, color="0.35", va="top"
    )
    label._mcexp_stamp = True
    return label


def stamp(fig, text: str):
    """Write ``text`` (what made the figure: its command, commit and machine) small along the
    figure's bottom edge, once, wrapped at the width of what is drawn so that it never widens
    the saved figure; returns the figure."""
    if not _stamped(fig):
        _stamp(fig, text, fig.get_tightbbox(fig.canvas.get_renderer()))  # inches
    return fig


def signed(text: str) -> str:
    """``text`` with each hyphen as a typographic minus sign (−), for signed numbers."""
    return text.replace("-", "\u2212")
