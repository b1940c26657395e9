"""Shared figure style: headless, deterministic, legible in a review.

Every chapter's plotting module calls :func:`use_report_style` once and draws
with :data:`DEVICE_COLORS` so a device has the same colour everywhere.
"""

from __future__ import annotations

import sys

import matplotlib

if "ipykernel" not in sys.modules:
    matplotlib.use("Agg")  # headless outside a notebook; inside one, keep the inline backend

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

import imuchar_helpers.progress as progress
from imuchar_helpers.analysis.windowed import minmax_envelope
from imuchar_helpers.plugins import device_colors

DEVICE_COLORS = {
    **device_colors(),  # the plug-ins' devices (imuchar_helpers/plugins.py)
    "phone": "#2ca02c",
    "sim": "#9467bd",
}
FALLBACK_COLORS = ["#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e", "#8c564b"]


def use_report_style() -> None:
    """Set matplotlib defaults for report figures (sizes, grid, no timestamps in metadata)."""
    plt.rcParams.update(
        {
            "figure.dpi": 110,
            "savefig.dpi": 110,
            "figure.figsize": (10, 6),
            "figure.constrained_layout.use": True,
            "axes.grid": True,
            "grid.alpha": 0.3,
            "axes.titlesize": 11,
            "axes.labelsize": 10,
            "legend.fontsize": 9,
            "xtick.labelsize": 9,
            "ytick.labelsize": 9,
            "svg.hashsalt": "imuchar",
        }
    )


def png_bytes(fig, *, dpi: int = 110) -> bytes:
    """``fig`` as PNG bytes, without a timestamp or software tag, so two builds give the same image."""
    import io

    buffer = io.BytesIO()
    # A figure with a layout engine (the report style's constrained layout) already fits its canvas: drawing it
    # once is enough. bbox_inches="tight" would draw it twice (once only to measure it).
    tight = None if fig.get_layout_engine() is not None else "tight"
    fig.savefig(buffer, format="png", dpi=dpi, bbox_inches=tight, metadata={"Software": None})
    return buffer.getvalue()


def show(fig) -> None:
    """Display ``fig`` once in a notebook as an embedded PNG, whatever the backend, and release it."""
    from IPython.display import Image, display

    with progress.step(f"figure '{fig._suptitle.get_text() if fig._suptitle else ''}'"):
        data = png_bytes(fig)
    display(Image(data=data))
    plt.close(fig)


def device_color(device: str, index: int = 0) -> str:
    """The colour of ``device`` in every figure (a fallback cycle for unknown names)."""
    return DEVICE_COLORS.get(device.lower(), FALLBACK_COLORS[index % len(FALLBACK_COLORS)])


def envelope(time_s: np.ndarray, values: np.ndarray, max_points: int = 4000):
    """Min/max envelope of a long series for plotting.

    Splits the series into ``max_points // 2`` bins and returns, per bin, the
    bin's centre time with its minimum and maximum, so a 5 h record draws fast
    and every spike stays visible. O(N), read in blocks (``analysis.windowed``),
    so a memory-mapped channel is never copied whole.

    Returns
    -------
    (t_s, lo, hi) : tuple of numpy.ndarray
        Bin times (s) and the bin minimum and maximum (in the unit of ``values``).
        For a series already short enough, ``lo`` and ``hi`` are the samples.
    """
    values = np.asarray(values, dtype=float)
    bins = max(1, max_points // 2)
    if values.size <= max_points:
        return np.asarray(time_s, dtype=float), values, values
    edges = np.linspace(0, values.size, bins + 1).astype(int)
    lo, hi = minmax_envelope(values, edges)  # in blocks: no full-length temporary
    centre = np.asarray(time_s[(edges[:-1] + edges[1:]) // 2], dtype=float)
    return centre, lo, hi
