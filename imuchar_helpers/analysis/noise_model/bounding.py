"""The overbound: the smallest inflation of N, K and the Gauss-Markov σ whose ADEV bounds the measured curve."""

from __future__ import annotations

import math

import numpy as np
import scipy.optimize

from imuchar_helpers.analysis.allan import AllanResult
from imuchar_helpers.analysis.noise_model.results import NoiseModel, Overbound, term_units
from imuchar_helpers.analysis.noise_shapes import gm_shape
from imuchar_helpers.analysis.noise_terms import SHAPES, one_channel
from imuchar_helpers.errors import ImucharError
from imuchar_helpers.terms import Term, TermSet


def overbound(result: AllanResult, model: NoiseModel) -> Overbound:
    """The smallest inflation of N, K and the model's Gauss-Markov σ that bounds the measured curve.

    Over the model's fitted τ range, the overbound's Allan variance must be at
    or above the measured upper confidence bound (``result.upper``, at the
    result's confidence) at every τ. Its coefficients are the variances
    v = (N², K², s²_GM...) with v ≥ the best fit's (inflation ≥ 1); among
    those satisfying every bound, the one with the least total overbound
    variance relative to the bound, Σ_τ σ²_ob(τ)/σ²_upper(τ), is taken (a
    linear program, ``scipy.optimize.linprog``). Bias instability, quantization
    and ramp are not kept as terms (a filter takes white noise, random walk
    and Gauss-Markov states): their share is covered by the inflation. The
    model's periodic lines (``model.lines``) are kept as fitted and not
    inflated: they are the bench's disturbance, not a noise a filter carries,
    and only the part of the bound they leave is to be covered.

    Parameters
    ----------
    result : AllanResult
        The one-channel Allan result the model was fitted to.
    model : NoiseModel
        From :func:`fit_selected_model`.

    Returns
    -------
    Overbound
    """
    full, _ = one_channel(result, None)
    lo, hi = model.tau_range_s
    keep = (full.tau_s >= lo * (1 - 1e-9)) & (full.tau_s <= hi * (1 + 1e-9))
    tau, bound2 = full.tau_s[keep], full.upper[keep] ** 2
    lines = tuple(getattr(model, "lines", ()))
    line_avar = sum((line.avar(tau) for line in lines), np.zeros_like(tau))
    # What the noise terms must cover: the bound less the lines' share (at least a tenth of the bound, so that the
    # programme stays well scaled where a line's hump alone reaches it).
    target = np.maximum(bound2 - line_avar, 0.1 * bound2)
    names = ["N", "K"] + [f"GM{k + 1}" for k in range(len(model.gauss_markov))]
    base = [model.terms["N"].value ** 2 if "N" in model.terms else 0.0,
            model.terms["K"].value ** 2 if "K" in model.terms else 0.0]
    shapes = [SHAPES["N"](tau), SHAPES["K"](tau)]
    for gm in model.gauss_markov:
        base.append(gm.value**2)
        shapes.append(gm_shape(tau, gm.tau_c_s))
    a = np.column_stack(shapes) / target[:, None]  # relative to the bound: a @ v ≥ 1
    # Each column rescaled by its own size (the variance at which it alone reaches the bound somewhere), so that
    # every variable is of order one whatever the best fit's values: scaling by the best fit made a K² of 1e-17
    # a variable of 1e17 and the solver's tolerance then inflated N by hundreds.
    scale = 1.0 / np.max(a, axis=0)
    a_scaled = a * scale
    bounds = [(b / s, None) for b, s in zip(base, scale)]
    res = scipy.optimize.linprog(a_scaled.sum(axis=0), A_ub=-a_scaled, b_ub=-np.ones(tau.size) * (1 + 1e-9),
                                 bounds=bounds, method="highs")
    if not res.success:
        raise ImucharError(f"overbound: the linear program failed ({res.message}); check the Allan result")
    v = np.maximum(res.x * scale, np.array(base))
    # Guard against solver tolerance: scale everything up to meet every bound exactly.
    worst = float(np.max(1.0 / (a @ v)))
    if worst > 1.0:
        v = v * worst * (1 + 1e-12)
    units = term_units(model.rate_unit)
    terms = {}
    inflation = {}
    for name, value, b in zip(names[:2], v[:2], base[:2]):
        if value <= 0:
            continue
        terms[name] = Term(math.sqrt(value), math.sqrt(value), math.sqrt(value), units[name])
        inflation[name] = math.sqrt(value / b) if b > 0 else math.inf
    gms = []
    for k, gm in enumerate(model.gauss_markov):
        value = v[2 + k]
        sigma = math.sqrt(value)
        gms.append(Term(sigma, sigma, sigma, gm.unit, tau_c_s=gm.tau_c_s, tau_c_lower_s=gm.tau_c_s,
                        tau_c_upper_s=gm.tau_c_s))
        inflation[f"GM{k + 1}"] = sigma / gm.value
    ob_adev = np.sqrt(np.maximum(a @ v, 0.0) * target + line_avar)
    tightness = float(np.max(ob_adev / np.sqrt(bound2)))
    tau_range_s = (float(tau[0]), float(tau[-1]))
    return Overbound(TermSet(terms, "overbound", model.rate_unit, tau_range_s), tuple(gms), inflation, tau_range_s,
                     full.confidence, model.rate_unit, tightness, lines)
