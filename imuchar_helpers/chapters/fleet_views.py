"""The fleet chapter's tolerance sentence and figures, as ``notebooks/06_fleet.ipynb`` shows them.

The lot, its statistics and tables are :mod:`imuchar_helpers.chapters.fleet`'s;
here the tolerance factor is put in words (:func:`tolerance_markdown`, from
:func:`imuchar_helpers.analysis.fleet.tolerance_factor`) and every term's forest plot
is displayed (:func:`show_term_figures`, :func:`imuchar_helpers.plotting.common.show`).
"""

from __future__ import annotations

from imuchar_helpers.analysis.fleet import tolerance_factor
from imuchar_helpers.chapters.fleet import FLEET_TERMS, Lot, figure_terms, term_figure
from imuchar_helpers.plotting.common import show


def tolerance_markdown(lot: Lot, *, coverage: float, confidence: float) -> str:
    """The tolerance factor k for the lot's built units, exact and by Howe's approximation ("" under two units)."""
    n_units = len(lot.units) - len(lot.missing)
    if n_units < 2:
        return ""
    return (f"For {n_units} units at {coverage:.0%} coverage and {confidence:.0%} confidence: exact k = "
            f"{tolerance_factor(n_units, coverage=coverage, confidence=confidence):.4f} (Howe's approximation "
            f"{tolerance_factor(n_units, coverage=coverage, confidence=confidence, method='howe'):.4f}); "
            "a term with outliers uses the k of the units left.")


def show_term_figures(lot: Lot, analysis: dict) -> None:
    """Per device and sensor, the forest plot of every term some unit resolved (:func:`~.fleet.term_figure`)."""
    for device in lot.devices:
        for sensor in FLEET_TERMS:
            for key in figure_terms(analysis, device, sensor):
                show(term_figure(lot, analysis, device, sensor, key))
