"""Fit and select one channel's noise model: pilot, score every candidate, refit the best, bound it to the curve.

``docs/methods/noise-model.md`` describes each step.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from imuchar_helpers.analysis.allan import AllanResult
from imuchar_helpers.analysis.noise_model.intervals import (
    gauss_markov_terms,
    line_terms,
    power_law_terms,
    white_level,
)
from imuchar_helpers.analysis.noise_model.limits import clip_to_curve, fitted_range, white_level_shape, with_trust
from imuchar_helpers.analysis.noise_model.problem import fit_problems
from imuchar_helpers.analysis.noise_model.quality import quality_on_range
from imuchar_helpers.analysis.noise_model.results import CandidateFit, NoiseModel, term_units
from imuchar_helpers.analysis.noise_model.selection import (
    candidate_name,
    choose,
    common_covariance,
    parse_candidates,
)
from imuchar_helpers.analysis.noise_model.views import selection_sentence
from imuchar_helpers.analysis.noise_shapes import line_shape
from imuchar_helpers.analysis.noise_terms import analysis_range, one_channel, subset
from imuchar_helpers.errors import ImucharError, positive_number
from imuchar_helpers.terms import TermSet


def fit_selected_model(
    result: AllanResult,
    *,
    fs: float,
    candidates=None,
    max_gauss_markov: int = 2,
    rate_unit: str = "deg/s",
    tau_range_s="auto",
    lines=(),
) -> NoiseModel:
    """Fit and select the noise model of one channel's Allan curve (see the module docstring).

    Parameters
    ----------
    result : AllanResult
        One channel's Allan deviation (``allan_deviation`` of a 1-D rate, or
        ``result.channel(i)``), overlapping estimator; any τ grid ("dense" is
        what the chapter uses).
    fs : float
        Sampling rate of the rate data, Hz.
    candidates : sequence of str or of term tuples, optional
        Models to try, e.g. ``["N+B+K", "N+K+GM", "N+K+GM+GM"]``. Default:
        N plus every subset of {Q, B, K, R} that has K wherever it has R,
        each with 0..``max_gauss_markov`` Gauss-Markov processes (36 models
        for 2).
    max_gauss_markov : int, default 2
        Most Gauss-Markov processes in a candidate (0 to 3). Three are allowed on request: by default two, since
        a sum of three slow processes can mimic a flicker floor (one 5 h validation record in ten took
        N+K+GM1+GM2+GM3 for N+B+K), and on the real ADIS16405 units no axis selected more than two.
    rate_unit : str, default "deg/s"
        Unit of the rate the ADEV was computed from ("deg/s", "rad/s",
        "m/s²"); only names the term units (Q in U·s, N in U·√s, ...).
    tau_range_s : "auto", None or (low, high)
        τ range fitted (:func:`imuchar_helpers.analysis.noise_terms.analysis_range`;
        "auto" leaves out a leading filter hump, which no term models).
    lines : sequence of float or of PeriodicLine, optional
        Frequencies (Hz) of periodic lines found in the spectrum
        (:func:`imuchar_helpers.analysis.periodic_lines.find_periodic_lines`): each is a term of known
        frequency and fitted power in every candidate (``NoiseModel.lines``). Default: none.

    Returns
    -------
    NoiseModel

    Raises
    ------
    ImucharError
        Not an AllanResult, several channels, fewer than 3 τ points, a bad
        candidate or ``max_gauss_markov`` outside 0..3.
    """
    fs = positive_number(fs, "fit_selected_model: fs [Hz]")
    if isinstance(result, AllanResult) and result.adev.ndim != 1:
        raise ImucharError(
            f"fit_selected_model: the Allan result has {result.n_channels} channels; pass result.channel(i)"
        )
    if not (isinstance(max_gauss_markov, (int, np.integer)) and 0 <= int(max_gauss_markov) <= 3):
        raise ImucharError(f"fit_selected_model: max_gauss_markov must be 0, 1, 2 or 3, got {max_gauss_markov!r}")
    full, _ = one_channel(result, None)
    freqs = line_frequencies(lines, fs)
    one, range_note = fitted_part(full, lines, fs, tau_range_s)
    specs = parse_candidates(candidates, int(max_gauss_markov))
    problem, every = fit_problems(one, fs, freqs)
    units = term_units(rate_unit)
    common = common_covariance(problem, int(max_gauss_markov))
    scored, best_index, final, rescored_from = choose(problem, specs, common, one.confidence)
    _, _, terms, n_gm, k = scored[best_index]
    tau0 = 1.0 / fs
    model_terms = power_law_terms(final, terms, units)
    gm_terms, filter_terms, short = gauss_markov_terms(final, len(terms), n_gm, units, tau0, float(one.tau_s[0]))
    fitted_lines = line_terms(final, len(terms), n_gm, freqs, rate_unit, tau0)
    white_fitted = None
    if short:
        white_fitted, model_terms["N"] = white_level(final, terms, n_gm, short, units, tau0)
    quality = quality_on_range(full, one, every, final.fit, final.chi2, final.dof)
    candidate_fits = tuple(
        CandidateFit(candidate_name(t, g), t, g, kk, float(f.chi2), float(crit), i == best_index)
        for i, (crit, f, t, g, kk) in enumerate(scored)
    )
    dropped = len(model_terms) < len(terms) or len(gm_terms) + len(filter_terms) < n_gm
    selected_by = selection_sentence(candidate_fits, problem.tau.size, dropped=dropped, range_note=range_note,
                                     rescored_from=rescored_from)
    fitted_one = fitted_range(one)
    shape = white_level_shape(fitted_one, model_terms, filter_terms, white_fitted, tau0)
    model_terms, gm_terms, clipped = clip_to_curve(fitted_one, model_terms, gm_terms, shape)
    tau_range_s = (float(fitted_one.tau_s[0]), float(fitted_one.tau_s[-1]))
    draft = NoiseModel(
        terms=TermSet(model_terms, "selected model", rate_unit, tau_range_s, candidate_name(terms, n_gm)),
        gauss_markov=tuple(sorted(gm_terms, key=lambda g: g.tau_c_s)),
        output_filter=tuple(sorted(filter_terms, key=lambda g: g.tau_c_s)),
        white_fitted=white_fitted,
        fit_quality=quality,
        candidates=candidate_fits,
        selected_by=selected_by,
        tau_range_s=tau_range_s,
        rate_unit=rate_unit,
        lines=tuple(fitted_lines),
    )
    return with_trust(draft, fitted_one, quality, problem.discrepancy, clipped, shape)


def line_frequencies(lines, fs: float) -> tuple[float, ...]:
    """The periodic lines' frequencies (Hz) from floats or periodic lines (their ``freq_hz``), each in (0, fs/2)."""
    out = []
    for line in lines or ():
        freq = getattr(line, "freq_hz", line)
        try:
            freq = float(freq)
        except (TypeError, ValueError):
            raise ImucharError(f"fit_selected_model: lines = {lines!r}; give frequencies in Hz") from None
        if not 0.0 < freq < 0.5 * fs:
            raise ImucharError(f"fit_selected_model: a line at {freq!r} Hz is not between 0 and fs/2 = {0.5 * fs:g} Hz")
        out.append(freq)
    return tuple(out)


def fitted_part(full: AllanResult, lines, fs: float, tau_range_s) -> tuple[AllanResult, str | None]:
    """The τ the model is fitted on (:func:`analysis_range`), found on the curve without the lines' humps.

    A line's hump near τ ≈ 0.37/f bends the curve's local slope, which the lower edge of the range is read from;
    the edge is therefore found on σ² less each line's Allan variance at its spectrum's power (lines given as
    :class:`~imuchar_helpers.analysis.periodic_lines.PeriodicLine`; frequencies alone leave the curve as it is).
    """
    lines = [line for line in lines or () if getattr(line, "power", None)]
    if not lines or tau_range_s is None or not isinstance(tau_range_s, str):
        return analysis_range(full, tau_range_s=tau_range_s)
    share = sum(line.power * line_shape(full.tau_s, line.freq_hz, 1.0 / fs) for line in lines)
    scale = np.sqrt(np.maximum(1.0 - share / full.avar, 0.05))
    clean = dataclasses.replace(full, adev=full.adev * scale, lower=full.lower * scale, upper=full.upper * scale)
    part, note = analysis_range(clean, tau_range_s=tau_range_s)
    return subset(full, np.searchsorted(full.tau_s, part.tau_s)), note
