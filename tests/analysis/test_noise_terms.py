"""Tests of imuchar_helpers.analysis.noise_terms (IEEE Std 952 terms from Allan deviation).

Analytic: exact model curves with tiny bounds must give back their
coefficients. Synthetic records from imuchar_helpers.analysis.noise (whose Allan levels
are verified against allantools) must give back N, B, K within the reported
95 % bounds, and white noise alone must never yield a confident B or K.
Outside reference: a real phone recording. Properties: scaling, JSON.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from imuchar_helpers.analysis.allan import AllanResult, allan_deviation, chi2_bounds
from imuchar_helpers.analysis.noise import flicker_noise, random_walk_noise, white_noise
from imuchar_helpers.analysis.noise_model import fit_selected_model
from imuchar_helpers.analysis.noise_terms import (
    BIAS_INSTABILITY_FACTOR,
    analysis_range,
    fit_noise_model,
    local_slopes,
    model_adev,
    report_json,
    report_terms,
    slope_method,
)
from imuchar_helpers.errors import ImucharError
from imuchar_helpers.terms import Term, TermSet

SHARED = Path(__file__).resolve().parents[2].parent / "shared" / "data"
FS = 20.0
B_TRUE = 6.0 / 3600.0  # 6 deg/h in deg/s, the Epson datasheet bias instability


def _model_result(tau_s, *, Q=0.0, N=0.0, B=0.0, K=0.0, R=0.0, edf=1e9) -> AllanResult:
    """An AllanResult that *is* the IEEE 952 model curve, with bounds from a huge EDF."""
    tau_s = np.asarray(tau_s, dtype=float)
    avar = (3 * Q**2 / tau_s**2 + N**2 / tau_s + 2 * math.log(2) / math.pi * B**2 + K**2 * tau_s / 3
            + R**2 * tau_s**2 / 2)
    adev = np.sqrt(avar)
    edf_array = np.full(tau_s.size, float(edf))
    lower, upper = chi2_bounds(adev, edf_array, 0.683)
    m = np.round(tau_s * FS).astype(int)
    return AllanResult(tau_s=tau_s, adev=adev, lower=lower, upper=upper, n_terms=np.full(tau_s.size, 10**9),
                       edf=edf_array, fs_hz=FS, m=m)


def _record(seconds, *, N=0.0, B=0.0, K=0.0, seed=0):
    rng = np.random.default_rng(seed)
    n = int(seconds * FS)
    rate = np.zeros(n)
    if N:
        rate += white_noise(n, FS, N, rng=rng)
    if B:
        rate += flicker_noise(n, FS, B, rng=rng)
    if K:
        rate += random_walk_noise(n, FS, K, rng=rng)
    return rate


TAU_GRID = np.unique(np.round(np.logspace(0, 8, 161))) / FS  # 0.05 s to 5e6 s


# --------------------------------------------------------------------------- analytic


def test_exact_white_plus_random_walk_curve():
    """N = 1e-3, K = 1e-5 (no flicker, crossing at 173 s): the −½ and +½ lines are read, and B is *not* invented.

    The slope method reads each line where the local slope is closest to its
    target; the other term's share there is below 0.1 %.
    """
    result = _model_result(TAU_GRID, N=1e-3, K=1e-5)
    terms = slope_method(result, rate_unit="deg/s", tau_range_s=None)
    assert terms["N"].value == pytest.approx(1e-3, rel=1e-3)
    assert terms["K"].value == pytest.approx(1e-5, rel=1e-3)
    assert not terms["B"].resolved and "explained by the −½ and +½ lines" in terms["B"].reason
    fit = fit_noise_model(result, rate_unit="deg/s", tau_range_s=None)
    assert fit["N"].value == pytest.approx(1e-3, rel=1e-6)
    assert fit["K"].value == pytest.approx(1e-5, rel=1e-6)
    assert not fit["B"].resolved


def test_exact_five_term_curve_is_fitted_exactly():
    # Each term dominates in turn: Q below 0.07 s, N to 9 s, B to 3300 s, K to 1e5 s, then R.
    coefficients = {"Q": 3e-4, "N": 2e-3, "B": 1e-3, "K": 2e-5, "R": 5e-8}
    result = _model_result(TAU_GRID, **coefficients)
    fit = fit_noise_model(result, rate_unit="deg/s", tau_range_s=None)
    for symbol, value in coefficients.items():
        assert fit[symbol].value == pytest.approx(value, rel=1e-6), symbol
    np.testing.assert_allclose(model_adev(fit, TAU_GRID), result.adev, rtol=1e-8)


def test_slope_method_b_from_a_clear_floor():
    """Well separated regions: B = σ_min/0.6643 within the analytic overlap (the floor is raised by N and K)."""
    result = _model_result(TAU_GRID, N=1e-4, B=1e-3, K=1e-6)
    terms = slope_method(result, rate_unit="deg/s", tau_range_s=None)
    tau_min = terms["B"].tau_s
    overlap = math.sqrt(1 + ((1e-4) ** 2 / tau_min + (1e-6) ** 2 * tau_min / 3) / (BIAS_INSTABILITY_FACTOR * 1e-3) ** 2)
    assert terms["B"].value == pytest.approx(1e-3 * overlap, rel=1e-6)
    assert terms["B"].value >= 1e-3  # the slope-line value can only be biased up


def test_unit_conversions():
    """ARW = 60·N, BI = 3600·B, RRW = 216000·K for deg/s; rad/s converts to deg; accel: VRW = 60·N,
    mg = B/9.80665e-3.
    """
    result = _model_result(TAU_GRID, Q=3e-4, N=2e-3, B=1e-3, K=2e-5, R=5e-8)
    gyro = fit_noise_model(result, rate_unit="deg/s", tau_range_s=None)
    assert report_terms(gyro)["arw_deg_rt_hr"].value == pytest.approx(60 * gyro["N"].value)
    assert report_terms(gyro)["bias_instability_deg_hr"].value == pytest.approx(3600 * gyro["B"].value)
    assert report_terms(gyro)["rrw_deg_hr_rt_hr"].value == pytest.approx(216000 * gyro["K"].value)
    assert report_terms(gyro)["quantization_deg"].value == pytest.approx(gyro["Q"].value)
    assert report_terms(gyro)["rate_ramp_deg_hr2"].value == pytest.approx(3600**2 * gyro["R"].value)
    assert report_terms(gyro)["arw_deg_rt_hr"].unit == "deg/√h" and gyro["N"].unit == "deg/√s"
    radians = fit_noise_model(result, rate_unit="rad/s", tau_range_s=None)
    assert report_terms(radians)["arw_deg_rt_hr"].value == pytest.approx(60 * 180 / math.pi * radians["N"].value)
    assert radians["N"].unit == "rad/√s"
    accel = fit_noise_model(result, rate_unit="m/s²", tau_range_s=None)
    assert report_terms(accel)["vrw_m_s_rt_hr"].value == pytest.approx(60 * accel["N"].value)
    assert report_terms(accel)["bias_instability_mg"].value == pytest.approx(accel["B"].value / 9.80665e-3)
    assert report_terms(accel)["bias_instability_m_s2"].value == pytest.approx(accel["B"].value)
    assert report_terms(accel)["accel_random_walk_m_s2_rt_hr"].value == pytest.approx(60 * accel["K"].value)
    with pytest.raises(KeyError, match="arw_deg_rt_hr"):
        report_terms(accel)["arw_deg_rt_hr"]  # noqa: B018 - an accelerometer has no ARW


# --------------------------------------------------------------------------- synthetic records


def test_white_noise_slope_and_recovery():
    """White noise only (ARW 0.2 deg/√h, 1 h): slope −½; N within its 95 % bounds; nothing else confident.

    The 95 % interval fails by chance 1 time in 20; the seed is fixed, so this
    is deterministic, and test_white_noise_never_yields_b_or_k checks the
    false-resolution rate over many seeds.
    """
    density = 0.2 / 60
    result = allan_deviation(_record(3600, N=density), FS, taus="dense", noise_model="auto", confidence=0.95)
    slope, slope_se = local_slopes(result)
    reliable = slope_se <= 0.1
    assert np.median(slope[reliable]) == pytest.approx(-0.5, abs=0.02)
    assert np.all(np.abs(slope[reliable] + 0.5) < 3 * slope_se[reliable] + 0.01)
    for terms in (slope_method(result, rate_unit="deg/s"), fit_noise_model(result, rate_unit="deg/s")):
        assert terms["N"].lower <= density <= terms["N"].upper
        assert report_terms(terms)["arw_deg_rt_hr"].value == pytest.approx(0.2, rel=0.02)
        for symbol in ("Q", "B", "K", "R"):
            term = terms[symbol]
            assert term.value is None and term.lower is None and term.reason
            assert term.upper is not None and term.upper > 0  # an honest upper bound, not a number


@pytest.mark.slow
def test_white_noise_never_yields_b_or_k():
    """Across 12 white-noise records, no method ever reports B, K, Q or R as resolved."""
    for seed in range(12):
        result = allan_deviation(_record(1800, N=1e-3, seed=100 + seed), FS, taus="dense", noise_model="auto")
        for terms in (slope_method(result, rate_unit="deg/s"), fit_noise_model(result, rate_unit="deg/s")):
            resolved = [s for s in ("Q", "B", "K", "R") if terms[s].resolved]
            assert resolved == [], (seed, terms.method, resolved)


def test_random_walk_slope_and_recovery():
    """Rate random walk K = 1e-4 deg/s/√s (RRW 21.6 deg/h/√h) with a little white noise, 1 h.

    The +½ region spans 1–30 s with EDF in the hundreds, so K read at its
    point has a 95 % interval of a few percent; the true K must lie in it.
    """
    rrw = 1e-4
    result = allan_deviation(_record(3600, N=rrw * 0.05, K=rrw, seed=1), FS, taus="dense", noise_model="auto",
                             confidence=0.95)
    terms = slope_method(result, rate_unit="deg/s")
    assert terms["K"].resolved and terms["K"].lower <= rrw <= terms["K"].upper
    assert terms["K"].value == pytest.approx(rrw, rel=0.1)
    slope, _ = local_slopes(result)
    assert slope[np.argmin(np.abs(result.tau_s - 10.0))] == pytest.approx(0.5, abs=0.1)


def test_flicker_floor_gives_b():
    """White + flicker (B = 6 deg/h, crossing at 0.2 s), 4 h: the slope method's B lies in its 95 % bounds.

    The floor is raised above 0.6643·B by the −½ line only by √(1 + 0.2/τ_min)
    ≈ 0.1 % at τ_min ≈ 100 s, far inside the χ² interval there (±5 %).
    """
    density = BIAS_INSTABILITY_FACTOR * B_TRUE * math.sqrt(0.2)
    result = allan_deviation(_record(4 * 3600, N=density, B=B_TRUE, seed=0), FS, taus="dense", noise_model="auto",
                             confidence=0.95)
    terms = slope_method(result, rate_unit="deg/s")
    assert terms["B"].resolved and terms["B"].lower <= B_TRUE <= terms["B"].upper
    assert report_terms(terms)["bias_instability_deg_hr"].value == pytest.approx(6.0, rel=0.1)


def test_fit_recovers_n_b_k_together():
    """White + flicker + random walk, 4 h at 20 Hz (ARW 0.047 deg/√h, BI 6 deg/h, RRW 72 deg/h/√h).

    N crosses the floor at 0.5 s and K at 50 s, so each term dominates over
    about a decade. The truth must lie in each term's 95 % bounds; the
    relative-error limits (3 % N, 5 % B, 30 % K) are about 3× the scatter
    seen over 8 seeds (1 %, 2 %, 10 %).
    """
    density = BIAS_INSTABILITY_FACTOR * B_TRUE * math.sqrt(0.5)
    rrw = BIAS_INSTABILITY_FACTOR * B_TRUE * math.sqrt(3 / 50)
    rate = _record(4 * 3600, N=density, B=B_TRUE, K=rrw, seed=3)
    result = allan_deviation(rate, FS, taus="dense", noise_model="auto", confidence=0.95)
    fit = fit_noise_model(result, rate_unit="deg/s")
    for symbol, truth, limit in (("N", density, 0.03), ("B", B_TRUE, 0.05), ("K", rrw, 0.3)):
        term = fit[symbol]
        assert term.resolved, (symbol, term.reason)
        assert term.lower <= truth <= term.upper, symbol
        assert term.value == pytest.approx(truth, rel=limit), symbol
    assert not fit["Q"].resolved and not fit["R"].resolved


def test_filter_hump_is_left_out():
    """Moving-average filtered white noise (2 s boxcar) rises to a hump before falling along −½.

    'auto' drops the hump: N comes out right (the boxcar keeps the white
    level beyond its length) and the rising part is not taken for a random walk.
    Past the hump a 1 h record at 20 Hz knows N to about 6 %: on 16 seeds the weighted fit's N was
    −4.5 ± 7.1 % and the selected model's −2.3 ± 6.4 % (with the range starting where the −½ slope holds for a
    quarter decade; −5.4 ± 4.9 % and −5.6 ± 6.5 % from the first point past the hump near −½), so one seed is
    held to 10 %.
    """
    density = 1e-3
    raw = _record(3600, N=density, seed=4)
    width = int(2.0 * FS)
    filtered = np.convolve(raw, np.ones(width) / width, mode="valid")
    result = allan_deviation(filtered, FS, taus="dense", noise_model="auto")
    terms = slope_method(result, rate_unit="deg/s")
    assert "left out" in terms["N"].method
    assert terms.tau_range_s[0] > 2.0
    assert terms["N"].value == pytest.approx(density, rel=0.05)
    assert not terms["K"].resolved
    fit = fit_noise_model(result, rate_unit="deg/s")
    assert fit["N"].value == pytest.approx(density, rel=0.10)
    model = fit_selected_model(result, fs=FS)
    assert "rises to a maximum" in model.selected_by and model.tau_range_s[0] > 2.0
    assert model.terms["N"].value == pytest.approx(density, rel=0.10)
    whole, note = analysis_range(result, tau_range_s=None)
    assert note is None and whole.tau_s.size == result.tau_s.size
    explicit, note = analysis_range(result, tau_range_s=(1.0, 100.0))
    assert explicit.tau_s.min() >= 1.0 and explicit.tau_s.max() <= 100.0 and "caller" in note


def test_real_phone_gyro_terms(samsung_gyro_rad_s):
    """Samsung S5 still on a table (real; 100 Hz decimated to 10 Hz with a zero-phase filter).

    Its ADEV rises to a hump at ≈ 2.5 s (the decimation filter), then falls
    along −½. The two methods must agree on ARW within 15 % on every axis,
    neither may read the hump as rate random walk, and the fit finds a floor.
    """
    gyro = samsung_gyro_rad_s
    result = allan_deviation(gyro, 10.0, taus="dense", noise_model="auto")
    for axis in range(3):
        slope = slope_method(result, channel=axis, rate_unit="rad/s")
        fit = fit_noise_model(result, channel=axis, rate_unit="rad/s")
        arw = report_terms(fit)["arw_deg_rt_hr"].value
        assert report_terms(slope)["arw_deg_rt_hr"].value == pytest.approx(arw, rel=0.15)
        assert slope.tau_range_s[0] > 2.5  # the hump is out
        assert not slope["K"].resolved
        assert fit["B"].resolved and report_terms(fit)["bias_instability_deg_hr"].value > 0


# --------------------------------------------------------------------------- JSON, errors, properties


def test_report_json_is_plain_json():
    result = allan_deviation(_record(600, N=1e-3, seed=2), FS, taus="dense")
    terms = slope_method(result, rate_unit="deg/s")
    payload = report_json(terms)
    assert set(payload) == {"quantization_deg", "arw_deg_rt_hr", "bias_instability_deg_hr", "rrw_deg_hr_rt_hr",
                            "rate_ramp_deg_hr2"}
    for entry in payload.values():
        assert set(entry) == {"value", "lower", "upper", "method", "reason", "unit"}
        assert all(v is None or type(v) is float for k, v in entry.items() if k in ("value", "lower", "upper"))
    assert payload["rrw_deg_hr_rt_hr"]["value"] is None and payload["rrw_deg_hr_rt_hr"]["reason"]
    assert json.loads(json.dumps(payload)) == payload
    fit = fit_noise_model(result, rate_unit="deg/s")
    assert isinstance(terms, TermSet) and (terms.method, terms.rate_unit, terms.fitted) == ("slope", "deg/s", None)
    assert isinstance(fit, TermSet) and fit.method == "fit" and set(fit.fitted) == set("QNBKR")
    assert Term(float("nan"), None, None, "deg", "m").to_json()["value"] is None


def test_errors():
    two = allan_deviation(np.random.default_rng(0).standard_normal((2000, 2)), FS)
    with pytest.raises(ImucharError, match="pass channel=0..1"):
        slope_method(two, rate_unit="deg/s")
    with pytest.raises(ImucharError, match="rate_unit='furlongs'"):
        slope_method(two, channel=0, rate_unit="furlongs")
    with pytest.raises(ImucharError, match="terms="):
        fit_noise_model(two, channel=0, rate_unit="deg/s", terms=("N", "X"))
    with pytest.raises(ImucharError, match="AllanResult"):
        fit_noise_model(np.zeros(5), rate_unit="deg/s")
    short = allan_deviation(np.random.default_rng(0).standard_normal(5), FS)
    with pytest.raises(ImucharError, match="at least 3 τ points"):
        slope_method(short, rate_unit="deg/s")
    with pytest.raises(ImucharError, match="tau_range_s"):
        slope_method(two, channel=0, rate_unit="deg/s", tau_range_s="manual")
    with pytest.raises(ImucharError, match="points left"):
        fit_noise_model(two, channel=0, rate_unit="deg/s", tau_range_s=(1e3, 1e4))


def test_left_out_terms_are_reported_unresolved():
    result = _model_result(TAU_GRID, N=1e-3, B=1e-3)
    fit = fit_noise_model(result, rate_unit="deg/s", terms=("N", "B"), tau_range_s=None)
    assert fit["N"].resolved and fit["B"].resolved
    assert not fit["K"].resolved and "left out of the fitted model" in fit["K"].reason


@settings(max_examples=15, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(seed=st.integers(min_value=0, max_value=2**31), scale=st.floats(min_value=1e-4, max_value=1e4))
@pytest.mark.slow
def test_property_terms_scale_with_the_rate(seed, scale):
    """Multiplying the rate by c multiplies every coefficient and bound by c (both methods)."""
    rate = _record(300, N=1e-3, K=1e-5, seed=seed % 1000)
    base = allan_deviation(rate, FS, taus="dense")
    scaled = allan_deviation(scale * rate, FS, taus="dense")
    for method in (slope_method, fit_noise_model):
        a, b = method(base, rate_unit="deg/s"), method(scaled, rate_unit="deg/s")
        for symbol in ("N", "B", "K"):
            ta, tb = a[symbol], b[symbol]
            assert ta.resolved == tb.resolved
            for x, y in ((ta.value, tb.value), (ta.upper, tb.upper)):
                if x is not None:
                    assert y == pytest.approx(scale * x, rel=1e-6)
