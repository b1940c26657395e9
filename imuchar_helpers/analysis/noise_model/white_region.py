"""White noise alone where a short record's curve follows −½: the span, and N fitted there.

On a record too short to read the longer-τ terms (bias instability B, random walk K and ramp R are read at τ it
barely reaches), the model published and drawn is what the curve supports: white noise N alone, fitted by the
selected model's GLS (:func:`~imuchar_helpers.analysis.noise_model.fit_selected_model`, the one candidate "N") on the
widest span of the selection's fitted range where N/√τ lies inside the measured curve's band (68 %) at **every**
point. Outside that span the curve is not white noise and nothing is drawn through it: below it the sensor's own
low-pass filter and decimation pull the curve under the white line (or fast noise such as quantization lifts it over
it); above it the longer-τ terms rise, which the record does not resolve. :class:`WhiteRegion` says where, and by
how much, so that the chapter can say so.

The search is cheap: for every span of at least ``MIN_WHITE_POINTS`` points, the white level is the EDF-weighted
mean of ln(σ²τ) (each point's ln σ̂² has variance ≈ 2/ν); the spans whose line stays in the band are tried, widest
(in log τ) first, by the GLS fit itself, and the first whose fitted N/√τ stays in the band is kept.

Known limit (``docs/methods/noise-model.md``, short records): on 62 s records made the way a PX4's are, N's bias is
about +1 % and its spread 5–9 %, but the GLS interval covers the truth in only 41–54 % of records, since which span
is widest is itself random and the interval does not carry that.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from imuchar_helpers.analysis.allan import AllanResult
from imuchar_helpers.analysis.noise_model.fitting import fit_selected_model
from imuchar_helpers.analysis.noise_model.results import NoiseModel
from imuchar_helpers.analysis.noise_terms import one_channel
from imuchar_helpers.terms import plain

#: The fewest dense-grid points (a quarter decade at 20 a decade) a white span must hold.
MIN_WHITE_POINTS = 5
#: The GLS fit is tried on at most this many spans (widest first) before the search gives up.
MAX_TRIES = 8


@dataclass(frozen=True)
class WhiteRegion:
    """Where white noise alone explains a short record's curve, and what lies either side.

    Attributes
    ----------
    low_tau_s, high_tau_s : float
        The span N is fitted on and drawn over, s.
    first_tau_s : float
        The curve's first τ, s.
    below_first : float
        σ(τ)·√τ at ``first_tau_s`` over N, less one: negative where the curve lies under the white line there (the
        sensor's own low-pass filter), positive over it; 0 where the span starts at the first τ.
    last_tau_s : float
        The selection's last fitted τ, s.
    above_last : float
        σ(τ)·√τ at ``last_tau_s`` over N, less one (the longer-τ terms' share there); 0 where the span reaches it.
    selection : str
        The candidate the full selection chose on the whole fitted range (e.g. "N+K"), not published.
    selection_tau_s : (float, float)
        Its fitted range, s.
    """

    low_tau_s: float
    high_tau_s: float
    first_tau_s: float
    below_first: float
    last_tau_s: float
    above_last: float
    selection: str
    selection_tau_s: tuple

    @property
    def filter_below(self) -> bool:
        """Whether τ below the span lie under the white line (the sensor's own filter), not over it."""
        return self.below_first < 0

    def to_dict(self) -> dict:
        """The region as plain JSON types (metrics.json's ``noise_model.short_record``)."""
        return {"white_tau_s": [plain(self.low_tau_s), plain(self.high_tau_s)],
                "first_tau_s": plain(self.first_tau_s), "below_first": plain(self.below_first),
                "last_tau_s": plain(self.last_tau_s), "above_last": plain(self.above_last),
                "selection": self.selection,
                "selection_tau_s": [plain(self.selection_tau_s[0]), plain(self.selection_tau_s[1])]}


def _inside(one: AllanResult, model_adev: np.ndarray, index: np.ndarray) -> bool:
    return bool(np.all((model_adev >= one.lower[index]) & (model_adev <= one.upper[index])))


def white_spans(one: AllanResult, first: int, last: int) -> list[tuple[int, int]]:
    """Index spans (a, b) within [``first``, ``last``] of ``one`` whose EDF-weighted white line N/√τ lies inside every
    point's band, widest in log τ first (each a candidate for :func:`fit_white_noise`).
    """
    tau = one.tau_s
    y = np.log(np.maximum(one.avar, np.finfo(float).tiny) * tau)
    w = np.maximum(one.edf, 1e-9) / 2.0
    cw, cwy = np.concatenate([[0.0], np.cumsum(w)]), np.concatenate([[0.0], np.cumsum(w * y)])
    spans = []
    for a in range(first, last - MIN_WHITE_POINTS + 2):
        for b in range(last, a + MIN_WHITE_POINTS - 2, -1):
            index = np.arange(a, b + 1)
            level = math.exp((cwy[b + 1] - cwy[a]) / (cw[b + 1] - cw[a]))
            if _inside(one, np.sqrt(level / tau[index]), index):
                spans.append((a, b))
                break  # the widest span from a; shorter ones from a are tried only through a later a
    return sorted(spans, key=lambda s: -math.log(tau[s[1]] / tau[s[0]]))


def _region(one: AllanResult, model: NoiseModel, selected: NoiseModel, a: int, b: int, last: int) -> WhiteRegion:
    N = float(model.terms["N"].value)
    tau = one.tau_s
    white = one.adev * np.sqrt(tau) / N - 1.0
    return WhiteRegion(float(tau[a]), float(tau[b]), float(tau[0]), float(white[0]) if a > 0 else 0.0,
                       float(tau[last]), float(white[last]) if b < last else 0.0, selected.terms.name,
                       tuple(float(x) for x in selected.tau_range_s))


def fit_white_noise(result: AllanResult, selected: NoiseModel, *, fs: float,
                    rate_unit: str = "deg/s") -> tuple[NoiseModel, WhiteRegion] | None:
    """White noise N alone on the widest span of ``selected``'s fitted range where it stays in the curve's band.

    Parameters
    ----------
    result : AllanResult
        The one-channel Allan deviation ``selected`` was fitted to (the dense grid).
    selected : NoiseModel
        The full selection (:func:`fit_selected_model`): its fitted range bounds the search, and its model-free
        limits (over that whole range) bound every term the white model leaves out.
    fs : float
        Sampling rate, Hz.
    rate_unit : str
        As for :func:`fit_selected_model`.

    Returns
    -------
    (NoiseModel, WhiteRegion) or None
        The white model (candidate "N", fitted on the span; its trust's limits the tighter of the span's and the
        whole range's) and where it holds; None where no span of ``MIN_WHITE_POINTS`` points keeps a white line
        in the band.
    """
    one, _ = one_channel(result, None)
    lo, hi = selected.tau_range_s
    inside = np.flatnonzero((one.tau_s >= lo * (1 - 1e-9)) & (one.tau_s <= hi * (1 + 1e-9)))
    if inside.size < MIN_WHITE_POINTS:
        return None
    first, last = int(inside[0]), int(inside[-1])
    for a, b in white_spans(one, first, last)[:MAX_TRIES]:
        span = (float(one.tau_s[a]) * (1 - 1e-9), float(one.tau_s[b]) * (1 + 1e-9))
        model = fit_selected_model(one, fs=fs, candidates=["N"], max_gauss_markov=0, rate_unit=rate_unit,
                                   tau_range_s=span)
        index = np.arange(a, b + 1)
        if "N" not in model.terms or not _inside(one, model.adev(one.tau_s[index]), index):
            continue
        return _held_to(model, selected), _region(one, model, selected, a, b, last)
    return None


def _held_to(model: NoiseModel, selected: NoiseModel) -> NoiseModel:
    """``model`` whose trust's limits are the tighter of its span's and the selection's whole range's.

    N's stays the span's: below the span the sensor's own filter lowers the curve, and there σ·√τ is not N's limit.
    """
    if model.trust is None or selected.trust is None:
        return model
    limits = {name: value if name == "N" else min(value, selected.trust.limits.get(name, value))
              for name, value in model.trust.limits.items()}
    return dataclasses.replace(model, trust=dataclasses.replace(model.trust, limits=limits))
