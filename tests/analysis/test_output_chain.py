"""The noise model on records made the way MEMS parts make them: oversampled, low-pass filtered, decimated, quantized.

Synthetic output-chain records (``make validate`` runs the Monte Carlo; these pin one seed each), the model-free
limits, the overbound's scaling, and a real ADIS16405 record from ``../shared/data`` (skipped where absent).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.signal

from imuchar_helpers.analysis.allan import allan_deviation
from imuchar_helpers.analysis.noise import flicker_noise, white_noise
from imuchar_helpers.analysis.noise_limits import BAND_TOLERANCE, curve_limits
from imuchar_helpers.analysis.noise_model import NoiseModel, fit_selected_model, overbound
from imuchar_helpers.analysis.noise_terms import BIAS_INSTABILITY_FACTOR
from imuchar_helpers.analysis.periodic_lines import find_periodic_lines
from imuchar_helpers.terms import Term, TermSet

from conftest import read_adis16405

DEG_H = 1.0 / 3600.0


def bartlett_chain(hours, *, N, B, fs=100.0, factor=8, taps=15, lsb=None, seed=0):
    """White + flicker made at ``factor``×fs, a ``taps``-tap Bartlett FIR, decimated to fs, optionally quantized."""
    rng = np.random.default_rng(seed)
    n_hi = int(hours * 3600 * fs) * factor
    fast = white_noise(n_hi, fs * factor, N, rng=rng) + flicker_noise(n_hi, fs * factor, B, rng=rng)
    h = scipy.signal.windows.bartlett(taps + 2)[1:-1]
    out = scipy.signal.lfilter(h / h.sum(), 1.0, fast)[::factor]
    return np.round(out / lsb) * lsb if lsb else out


def _one(rate, fs=100.0):
    return allan_deviation(rate, fs, taus="dense", noise_model="auto")


@pytest.mark.slow
def test_bartlett_output_chain_gives_n_on_the_white_line_and_b_under_the_floor():
    """1 h, Bartlett ×8 and decimation, quantized at 1 LSB ≈ 0.5 σ: N within 5 %, B within 15 %, and the short-τ
    region below the white line is left out or modelled, not read as flicker.
    """
    N, B = 0.3 / 60, 8.0 * DEG_H
    rate = bartlett_chain(1.0, N=N, B=B, lsb=0.01, seed=3)
    result = _one(rate)
    model = fit_selected_model(result, fs=100.0)
    assert model.terms["N"].value == pytest.approx(N, rel=0.05), model.selected_by
    b = model.terms.get("B")
    floor = float(np.min(result.adev[result.edf >= 20]))  # the flat minimum where the curve is known to ±20 %
    assert b is None or b.value <= floor / BIAS_INSTABILITY_FACTOR * 1.1
    assert b is None or b.value == pytest.approx(B, rel=0.15) or model.gauss_markov
    assert model.trust.level in ("fits", "approximate"), model.trust
    assert model.trust.band_misfit <= BAND_TOLERANCE


def butterworth_chain(hours, *, N, fs=100.0, factor=4, lsb=None, seed=0):
    """White noise made at ``factor``×fs, a 2nd-order Butterworth at fs/4 (a consumer part's DLPF), decimated."""
    rng = np.random.default_rng(seed)
    fast = white_noise(int(hours * 3600 * fs) * factor, fs * factor, N, rng=rng)
    b, a = scipy.signal.butter(2, (fs / 4.0) / (fs * factor / 2.0))
    out = scipy.signal.lfilter(b, a, fast)[64::factor]
    return np.round(out / lsb) * lsb if lsb else out


@pytest.mark.slow
def test_an_iir_hump_is_left_out_to_where_the_white_line_holds():
    """A 2nd-order Butterworth makes σ(2τ0) > σ(τ0); one sample past that peak the slope is still about −0.36.
    The range starts where the −½ slope holds for a quarter decade (here 0.06–0.07 s), and N, the white level
    there (the filter passes 0.31 % more of it than 1 at 0 Hz through its aliases), is within 1 %.
    """
    N = 1.5 / 60
    rate = butterworth_chain(1.0, N=N, seed=5)
    result = _one(rate)
    assert result.adev[1] > result.adev[0]
    model = fit_selected_model(result, fs=100.0)
    assert 0.05 <= model.tau_range_s[0] <= 0.1, model.selected_by
    assert "rises to a maximum" in model.selected_by
    assert model.terms["N"].value == pytest.approx(N * math.sqrt(1.0031), rel=0.01)


@pytest.mark.slow
def test_published_terms_never_exceed_the_curves_limits():
    rate = bartlett_chain(0.5, N=0.3 / 60, B=8.0 * DEG_H, seed=4)
    result = _one(rate)
    model = fit_selected_model(result, fs=100.0)
    for name, term in model.terms.items():
        limit = model.trust.limits[name]
        assert term.value <= limit * (1 + 1e-12) and term.upper <= limit * (1 + 1e-12), name
    limits = curve_limits(result)
    assert limits["B"] == pytest.approx(float(np.min(limits["B"])))  # one number per term
    assert limits["B"] >= float(np.min(result.adev)) / BIAS_INSTABILITY_FACTOR


@pytest.mark.slow
def test_overbound_is_well_scaled_when_one_term_is_1e9_of_another():
    """An axis whose K is 1e-9 of its N (in σ at 1 s): the column-scaled programme inflates N by a few, not hundreds."""
    rng = np.random.default_rng(11)
    rate = white_noise(360_000, 100.0, 0.3 / 60, rng=rng)
    result = _one(rate)
    model = fit_selected_model(result, fs=100.0, candidates=["N"])
    n = model.terms["N"].value
    tiny = NoiseModel(TermSet({"N": model.terms["N"], "K": Term(1e-9 * n, 1e-9 * n, 1e-9 * n, "deg/s/√s")}), (),
                      model.fit_quality, model.candidates, model.selected_by, model.tau_range_s)
    bound = overbound(result, tiny)
    assert 1.0 <= bound.inflation["N"] < 3.0
    lo, hi = bound.tau_range_s
    keep = (result.tau_s >= lo) & (result.tau_s <= hi)
    ratio = bound.adev(result.tau_s[keep]) / result.upper[keep]
    assert np.all(ratio >= 1 - 1e-9)
    assert bound.tightness == pytest.approx(float(np.max(ratio)), rel=1e-6)
    assert bound.to_metrics()["tightness"] >= 1.0


# --------------------------------------------------------------------------- a real ADIS16405


@pytest.fixture(scope="module")
def adis_gyro():
    return read_adis16405(2, (1, 2, 3))


@pytest.mark.parametrize("axis", [0, 1])
@pytest.mark.slow
def test_real_adis16405_gyro(adis_gyro, axis):
    """The Done-when criteria on one real unit: N within 8 % of the −½ line at 1 s, B ≤ floor/0.6643 (+10 %), the
    model within 25 % of the curve's band over a fitted range that covers 0.5–500 s, overbound densities ≤ 3×.
    """
    result = _one(adis_gyro[:, axis])
    model = fit_selected_model(result, fs=100.0)
    line_1s = float(np.interp(0.0, np.log(result.tau_s), result.adev))  # σ(1 s)·√1
    assert model.terms["N"].value == pytest.approx(line_1s, rel=0.08), model.selected_by
    floor = float(np.min(result.adev[result.edf >= 20]))
    if "B" in model.terms:
        assert model.terms["B"].value <= floor / BIAS_INSTABILITY_FACTOR * 1.1
    low, high = model.tau_range_s
    assert low <= 0.5 and high >= 500.0
    assert model.trust.band_misfit <= BAND_TOLERANCE, model.trust
    bound = overbound(result, model)
    assert bound.terms["N"].value <= 3.0 * model.terms["N"].value
    if "K" in bound.terms and "K" in model.terms:
        assert bound.terms["K"].value <= 3.0 * model.terms["K"].value
    assert math.isfinite(bound.tightness)


@pytest.mark.slow
def test_ours_is_no_worse_than_the_peer_on_an_output_chain():
    """The PyPI ``allan-variance`` estimator (relative-error weighted NNLS of the IEEE 952 terms) on the same 1 h
    Bartlett-chain record: our N is no farther from the truth than the peer's, whose white term reads the filtered
    first τ (a bias of −5 % on this chain in ``make validate``), and our B is within 15 %. On B one record says
    little (both are within a few per cent); the Monte Carlo compares their spreads.
    """
    allan_variance = pytest.importorskip("allan_variance")
    N, B = 0.3 / 60, 8.0 * DEG_H
    rate = bartlett_chain(1.0, N=N, B=B, lsb=0.01, seed=7)
    model = fit_selected_model(_one(rate), fs=100.0)
    tau, avar = allan_variance.compute_avar(rate, 0.01)
    peer, _ = allan_variance.estimate_parameters(tau, avar)
    assert abs(model.terms["N"].value / N - 1) <= abs(peer["white"] / N - 1)
    assert model.terms["B"].value == pytest.approx(B, rel=0.15)


@pytest.mark.slow
def test_a_model_that_fails_its_own_test_is_not_kept():
    """Unit 3's accelerometer z: its curve flattens from 200 to 800 s before it rises. On the fullest model's
    covariance N+B+K (with Q and the filter's process) scores best, but on its own covariance it fails its χ² test
    (p ≈ 1e-5) and runs up to 1.9× above the curve near 1000 s; every candidate is then refitted on its own
    covariance, and the one chosen there (a slow Gauss-Markov process beside the walk) stays within the band. The
    axis carries a periodic line near 0.54 Hz, found in the spectrum as the chapter does.
    """
    rate = read_adis16405(3, (6,))[:, 0] * 9.80665
    result = _one(rate)
    model = fit_selected_model(result, fs=100.0, rate_unit="m/s²", lines=find_periodic_lines(rate, 100.0))
    assert "failed its own test of fit" in model.selected_by
    assert model.fit_quality.adequate, model.fit_quality
    assert model.trust.band_misfit <= BAND_TOLERANCE, model.trust
    assert any(g.tau_c_s > 50.0 for g in model.gauss_markov), model.gauss_markov
    chosen = next(c for c in model.candidates if c.selected)
    assert chosen.criterion == min(c.criterion for c in model.candidates)
