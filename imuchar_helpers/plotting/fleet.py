"""Fleet figures: one forest plot per term, the units of a lot side by side with the lot's tolerance band.

Layout choice: units down the page (the same order in every panel, so a unit
is found at once), one panel per axis, the value with its confidence bounds as
a horizontal bar. The grey band is the tolerance interval, the dashed line the
lot's median and the red line the datasheet; outliers are red diamonds, units
outside the band open circles, and a unit whose term is not resolved shows its
upper bound as a left-pointing triangle. Magnitudes are drawn on a log axis,
the scale they are analysed on.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.ticker import FuncFormatter

from imuchar_helpers.analysis.fleet import LotTerm
from imuchar_helpers.plotting.common import use_report_style

_OUTLIER = "#d62728"
_UNIT = "#1f77b4"
_TICKS = FuncFormatter(lambda value, _: f"{value:.3g}")


def plain_text(text: str) -> str:
    """User text (lot and unit names) for a figure: matplotlib would read a pair of ``$`` as mathtext."""
    return str(text).replace("$", r"\$")


def plot_lot_term(stats: Mapping[str, LotTerm], bounds: Mapping[str, list], *, label: str,
                  datasheet: float | None = None, title: str = "") -> Figure:
    """Forest plot of one term over a lot, one panel per axis.

    Parameters
    ----------
    stats : mapping of axis → LotTerm
        The lot's statistics of the term on each axis (:func:`imuchar_helpers.analysis.fleet.lot_term`).
    bounds : mapping of axis → list of (lower, upper)
        Each unit's confidence bounds in the term's unit, in the order of ``LotTerm.units`` (None where absent);
        for an unresolved term the upper bound alone.
    label : str
        The term with its unit, for the x axis.
    datasheet : float, optional
        The datasheet value, drawn as a vertical line.
    """
    use_report_style()
    axes_names = list(stats)
    units = next(iter(stats.values())).units if stats else ()
    height = 1.3 + 0.22 * max(len(units), 3)
    fig = Figure(figsize=(4.0 * max(len(axes_names), 1) + 1.2, height), layout="constrained")
    panels = fig.subplots(1, max(len(axes_names), 1), sharey=True, squeeze=False)[0]
    y = np.arange(len(units))
    for panel, axis in zip(panels, axes_names):
        term = stats[axis]
        ti = term.interval
        if ti is not None:
            panel.axvspan(ti.lower, ti.upper, color="0.85", zorder=0, label="tolerance interval (k = "
                                                                            f"{ti.k_factor:.2f})")
        if term.median is not None:
            panel.axvline(term.median, color="0.3", ls="--", lw=1, label="median")
        if datasheet is not None:
            panel.axvline(datasheet, color=_OUTLIER, lw=1.2, label="datasheet")
        for i, (unit, value) in enumerate(zip(term.units, term.values)):
            low, high = (bounds.get(axis) or [(None, None)] * len(units))[i] or (None, None)
            outlier, outside = unit in term.outliers, unit in term.outside
            color = _OUTLIER if outlier else _UNIT
            if value is None:
                if high is not None:
                    panel.plot([high], [i], marker="<", color="0.5", ls="none")
                continue
            if low is not None and high is not None:
                panel.plot([low, high], [i, i], color=color, lw=1.5, alpha=0.8)
            panel.plot([value], [i], marker="D" if outlier else "o", ms=6 if outlier else 4.5, color=color, ls="none",
                       mfc="white" if outside and not outlier else color)
        if term.scale == "log" and any(v is not None and v > 0 for v in term.values):
            panel.set_xscale("log")
            panel.xaxis.set_major_formatter(_TICKS)
            panel.xaxis.set_minor_formatter(_TICKS)
            panel.tick_params(axis="x", which="minor", labelsize=7)
        panel.set_title(f"{axis} axis: median {term.median:.4g}" if term.median is not None else f"{axis} axis")
        panel.set_xlabel(label)
        panel.grid(True, axis="x", which="both", alpha=0.3)
    panels[0].set_yticks(y, labels=[plain_text(u) for u in units])
    panels[0].invert_yaxis()
    handles, labels = panels[0].get_legend_handles_labels()
    for handle, text in ((Line2D([], [], marker="o", color=_UNIT, ls="-", lw=1.5), "unit, with its bounds"),
                         (Line2D([], [], marker="D", color=_OUTLIER, ls="none"), "outlier of the lot"),
                         (Line2D([], [], marker="o", color=_UNIT, mfc="white", ls="none"), "outside the interval"),
                         (Line2D([], [], marker="<", color="0.5", ls="none"), "not resolved: upper bound")):
        handles.append(handle)
        labels.append(text)
    fig.legend(handles, labels, loc="outside lower center", ncols=4, fontsize=8, frameon=False)
    if title:
        fig.suptitle(plain_text(title))
    return fig
