"""Sentences about a selected model, built from its results (the fitting code writes none)."""

from __future__ import annotations

from imuchar_helpers.analysis.noise_model.selection import RAMP_PENALTY, TAU_C_PENALTY, VARIANCE_PENALTY


def selection_sentence(candidates: tuple, n_points: int, *, dropped: bool, range_note: str | None,
                       rescored_from: tuple | None = None) -> str:
    """How the model was chosen and why it won, from its :class:`CandidateFit` list (``NoiseModel.selected_by``).

    Parameters
    ----------
    candidates : tuple of CandidateFit
        Every candidate scored, in the order tried, the selected one marked.
    n_points : int
        Number of τ points fitted.
    dropped : bool
        Whether terms fitted to a negligible size were dropped from the selected model.
    range_note : str or None
        What the fitted range left out (:func:`~imuchar_helpers.analysis.noise_terms.analysis_range`).
    rescored_from : (str, float) or None
        The pilot covariance's choice and its own χ² p-value, where it failed its test of fit and every candidate
        was scored on its own covariance instead (:func:`~imuchar_helpers.analysis.noise_model.selection.own_scores`).
    """
    ranked = sorted(candidates, key=lambda c: c.criterion)
    runner = ranked[1] if len(ranked) > 1 else None
    name = next(c.name for c in candidates if c.selected)
    return (
        f"χ² + {VARIANCE_PENALTY:.2f} per variance ({RAMP_PENALTY:.2f} for the ramp R) and {TAU_C_PENALTY:.2f} per "
        f"correlation time of a GLS fit to ln AVAR on {n_points} τ points (each added term must pass a "
        f"likelihood-ratio test at the 5 % level, the ramp at 1 %); all {len(candidates)} "
        + ("candidates scored on one covariance (that of the fullest model)" if rescored_from is None else
           f"candidates refitted on their own covariance and scored by χ² + ln det Σ, since {rescored_from[0]}, "
           f"the choice on the fullest model's covariance, failed its own test of fit (p = {rescored_from[1]:.1g})")
        + f": {name} has the lowest criterion ({ranked[0].criterion:.1f}"
        + (f"; next {runner.name} at {runner.criterion:.1f}" if runner else "")
        + ")"
        + ("; terms fitted to a negligible size dropped" if dropped else "")
        + (f"; {range_note}" if range_note else "")
    )
