"""Tests of imuchar_helpers.analysis.noise_model (selected noise model, Gauss-Markov, fit quality, overbound,
resolution).

Seeded short synthetic records pin the estimator (the Monte Carlo of bias and
coverage is ``make validate``); outside references are the NIST 1000-point
set (white frequency noise of known level) and the real phone record.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from imuchar_helpers.analysis.allan import allan_deviation
from imuchar_helpers.analysis.noise import flicker_noise, gauss_markov_noise, random_walk_noise, white_noise
from imuchar_helpers.analysis.noise_model import (
    NoiseModel,
    detect_resolution,
    fit_selected_model,
    gauss_markov_avar,
    overbound,
    precision_limit,
)
from imuchar_helpers.analysis.noise_terms import fit_noise_model
from imuchar_helpers.errors import ImucharError

SHARED = Path(__file__).resolve().parents[2].parent / "shared" / "data"
FS = 100.0
DEG_H = 1.0 / 3600.0


def _rate(hours, *, N=0.15 / 60, B=0.0, K=0.0, gm=None, seed=0, fs=FS):
    rng = np.random.default_rng(seed)
    n = int(hours * 3600 * fs)
    rate = white_noise(n, fs, N, rng=rng)
    if B:
        rate += flicker_noise(n, fs, B, rng=rng)
    if K:
        rate += random_walk_noise(n, fs, K, rng=rng)
    if gm:
        rate += gauss_markov_noise(n, fs, gm[0], gm[1], rng=rng)
    return rate


def _fit(rate, fs=FS, **kwargs):
    result = allan_deviation(rate, fs, taus="dense", noise_model="auto")
    return result, fit_selected_model(result, fs=fs, **kwargs)


# --------------------------------------------------------------------------- closed form


def test_gauss_markov_avar_limits_and_simulation():
    """τ ≫ τc: white noise 2σ²τc/τ; τ ≪ τc: random walk (2/3)σ²τ/τc; and a simulated process agrees."""
    sigma, tau_c = 2.0, 5.0
    assert gauss_markov_avar([5000.0], sigma, tau_c)[0] == pytest.approx(2 * sigma**2 * tau_c / 5000.0, rel=2e-3)
    assert gauss_markov_avar([1e-3], sigma, tau_c)[0] == pytest.approx(2 / 3 * sigma**2 * 1e-3 / tau_c, rel=1e-3)
    # the series and the closed form join smoothly at τ/τc = 0.01
    near = gauss_markov_avar(tau_c * np.array([0.0099999, 0.0100001]), sigma, tau_c)
    assert near[1] / near[0] == pytest.approx(1.0, abs=1e-4)
    rate = gauss_markov_noise(400_000, 10.0, sigma, tau_c, rng=np.random.default_rng(4))
    assert rate.std() == pytest.approx(sigma, rel=0.05)
    result = allan_deviation(rate, 10.0, taus=[1.0, 10.0, 100.0])
    assert np.allclose(result.avar, gauss_markov_avar(result.tau_s, sigma, tau_c), rtol=0.12)


# --------------------------------------------------------------------------- the estimator on seeded records


@pytest.mark.slow
def test_white_flicker_random_walk_is_selected_and_recovered():
    """1 h at 100 Hz, K strong enough to show: N, B, K selected, N within 2 %, B within 20 %, K within 40 %."""
    N, B, K = 0.15 / 60, 5.0 * DEG_H, 100.0 / 216000
    _, model = _fit(_rate(1.0, N=N, B=B, K=K, seed=1))
    assert {"N", "B", "K"} <= set(model.terms)
    assert model.terms["N"].value == pytest.approx(N, rel=0.02)
    assert model.terms["B"].value == pytest.approx(B, rel=0.2)
    assert model.terms["K"].value == pytest.approx(K, rel=0.4)
    for term in model.terms.values():
        assert term.lower <= term.value <= term.upper
    assert model.fit_quality.adequate
    assert sum(c.selected for c in model.candidates) == 1 and "likelihood-ratio test" in model.selected_by


def test_published_value_is_the_mean_unbiased_one_inside_its_median_interval():
    """Value = median·exp(−s²/2) with s the sd of ln(value): below the interval's geometric centre by that factor."""
    import scipy.stats

    N, B, K = 0.15 / 60, 5.0 * DEG_H, 100.0 / 216000
    result, model = _fit(_rate(1.0, N=N, B=B, K=K, seed=1))
    z = float(scipy.stats.norm.ppf(0.5 + result.confidence / 2.0))
    for name, term in model.terms.items():
        median = math.sqrt(term.lower * term.upper)
        s = math.log(term.upper / term.lower) / (2.0 * z)
        assert term.value == pytest.approx(median * math.exp(-0.5 * min(s, 1.0) ** 2), rel=1e-9), name
    k = model.terms["K"]
    assert k.value < math.sqrt(k.lower * k.upper) * 0.997  # K known to about 10 %: a correction of about 0.6 %
    assert model.terms["N"].value == pytest.approx(math.sqrt(model.terms["N"].lower * model.terms["N"].upper),
                                                   rel=1e-4)


@pytest.mark.parametrize("seed", [0, 1, 2])
@pytest.mark.slow
def test_a_ramp_that_dominates_the_long_end_is_found_under_the_stricter_test(seed):
    """R such that its σ² at T/3 is 100× the random walk's: selected (RAMP_PENALTY, a 1 % test) and within 35 %."""
    from imuchar_helpers.analysis.noise_model import RAMP_PENALTY, VARIANCE_PENALTY

    assert RAMP_PENALTY > VARIANCE_PENALTY
    N, B, K, hours = 0.15 / 60, 5.0 * DEG_H, 25.0 / 216000, 2.0
    ramp = 10.0 * K * math.sqrt(2.0 / (hours * 3600.0))  # R τ/√2 = 10·K √(τ/3) at τ = T/3
    rate = _rate(hours, N=N, B=B, K=K, seed=seed)
    rate += ramp * np.arange(rate.size) / FS
    _, model = _fit(rate)
    assert "R" in model.terms and "K" in model.terms
    assert model.terms["R"].value == pytest.approx(ramp, rel=0.35)
    assert "the ramp at 1 %" in model.selected_by


def test_default_candidates_have_a_ramp_only_over_a_random_walk():
    """Marginality: R (τ² in σ²) never without K (τ) beneath it; 12 power-law sets × 0..2 GM = 36 models."""
    from imuchar_helpers.analysis.noise_model.selection import parse_candidates

    specs = parse_candidates(None, 2)
    assert len(specs) == 36 and len(set(specs)) == 36
    assert all("K" in terms for terms, _ in specs if "R" in terms)
    assert all("N" in terms for terms, _ in specs)


@pytest.mark.slow
def test_points_under_two_degrees_of_freedom_are_not_fitted_but_get_residuals():
    """The last τ (EDF ≈ 1, near half the record) stays out of the fit; it still has a residual."""
    from imuchar_helpers.analysis.noise_model import MIN_FIT_EDF
    from imuchar_helpers.analysis.noise_model.problem import thin_indices
    from imuchar_helpers.analysis.noise_terms import analysis_range, one_channel

    result, model = _fit(_rate(0.5, K=50.0 / 216000, seed=7))
    one, _ = analysis_range(one_channel(result, None)[0], tau_range_s="auto")
    thin = thin_indices(one.tau_s)
    fitted = int(np.sum(one.edf[thin] >= MIN_FIT_EDF))
    assert fitted < thin.size  # the grid reaches points with EDF < 2
    n_par = len(model.terms) + 2 * len(model.gauss_markov)
    assert model.fit_quality.dof == fitted - n_par
    residuals = np.asarray(model.fit_quality.normalised_residuals)
    assert residuals.size == result.tau_s.size and np.isfinite(residuals[-1])


def test_a_gauss_markov_at_the_edge_of_its_range_loses_to_the_term_it_mimics():
    """White noise plus a strong random walk, 1 h: a GM can only mimic K with τc at its longest (a third of the
    record); it is scored, not dropped, and N+K wins on the penalty of the GM's second parameter.
    """
    K = 100.0 / 216000
    _, model = _fit(_rate(1.0, K=K, seed=8), candidates=["N+K", "N+GM"])
    assert set(model.terms) == {"N", "K"} and not model.gauss_markov, model.selected_by
    assert [c.name for c in model.candidates] == ["N+K", "N+GM1"]
    assert model.terms["K"].value == pytest.approx(K, rel=0.4)


@pytest.mark.slow
def test_gauss_markov_bump_is_found():
    """White noise plus a GM process (σ 20 deg/h, τc 10 s): one GM with τc within 50 %, N within 5 %."""
    N = 0.15 / 60
    _, model = _fit(_rate(1.0, N=N, gm=(20.0 * DEG_H, 10.0), seed=2))
    assert len(model.gauss_markov) >= 1
    gm = min(model.gauss_markov, key=lambda g: abs(math.log(g.tau_c_s / 10.0)))
    assert gm.tau_c_s == pytest.approx(10.0, rel=0.5)
    assert gm.value == pytest.approx(20.0 * DEG_H, rel=0.3)
    assert gm.tau_c_lower_s <= gm.tau_c_s <= gm.tau_c_upper_s
    assert model.terms["N"].value == pytest.approx(N, rel=0.05)
    assert "GM1" in model.components([1.0, 10.0])


@pytest.mark.slow
def test_white_noise_alone_gets_no_extra_terms_and_fits():
    for seed in (3, 4):
        _, model = _fit(_rate(0.5, seed=seed))
        assert set(model.terms) == {"N"} and not model.gauss_markov, model.selected_by
        assert model.fit_quality.adequate and model.fit_quality.p_value > 0.01


def test_components_add_up_and_metrics_are_plain_json():
    result, model = _fit(_rate(0.5, B=5.0 * DEG_H, seed=5))
    tau = np.geomspace(0.01, 500, 30)
    total = sum(c**2 for c in model.components(tau).values())
    assert np.allclose(model.adev(tau) ** 2, total)
    metrics = model.to_metrics()
    assert set(metrics) >= {"terms", "gauss_markov", "fit_quality", "candidates", "selected_by"}
    assert set(metrics["fit_quality"]) == {"chi2", "dof", "p_value", "adequate", "misfit_tau_s"}
    for term in metrics["terms"].values():
        assert set(term) == {"value", "lower", "upper", "unit"}
    assert metrics["terms"]["N"]["unit"] == "deg/√s"
    assert json.loads(json.dumps(metrics)) == metrics
    residuals = model.fit_quality.normalised_residuals
    assert residuals.shape == result.tau_s.shape and np.isfinite(residuals).sum() > 10


def test_misfit_is_reported_where_the_model_cannot_follow():
    """Only N allowed against a curve with a strong GM bump: not adequate, and the bump's τ is named."""
    result = allan_deviation(_rate(1.0, gm=(30.0 * DEG_H, 20.0), seed=6), FS, taus="dense", noise_model="auto")
    model = fit_selected_model(result, fs=FS, candidates=["N"])
    assert [c.name for c in model.candidates] == ["N"]
    assert not model.fit_quality.adequate
    assert any(lo <= 40.0 <= hi or lo > 5.0 for lo, hi in model.fit_quality.misfit_tau_s)


def test_overbound_lies_above_the_upper_bound_with_the_least_inflation():
    result, model = _fit(_rate(1.0, B=5.0 * DEG_H, K=60.0 / 216000, gm=(10.0 * DEG_H, 30.0), seed=7))
    bound = overbound(result, model)
    lo, hi = model.tau_range_s
    keep = (result.tau_s >= lo) & (result.tau_s <= hi)
    assert np.all(bound.adev(result.tau_s[keep]) >= result.upper[keep] * (1 - 1e-9))
    assert all(v >= 1.0 for v in bound.inflation.values())
    assert set(bound.terms) <= {"N", "K"} and len(bound.gauss_markov) == len(model.gauss_markov)
    # smallest: shrinking every term by 1 % breaks the bound somewhere
    shrunk = np.sqrt(sum(0.98 * c**2 for c in bound.components(result.tau_s[keep]).values()))
    assert np.any(shrunk < result.upper[keep])
    assert json.loads(json.dumps(bound.to_metrics())) == bound.to_metrics()


def test_errors():
    two = allan_deviation(np.random.default_rng(0).standard_normal((5000, 2)), FS)
    with pytest.raises(ImucharError, match="channel"):
        fit_selected_model(two, fs=FS)
    one = two.channel(0)
    with pytest.raises(ImucharError, match="max_gauss_markov"):
        fit_selected_model(one, fs=FS, max_gauss_markov=4)
    with pytest.raises(ImucharError, match="candidate"):
        fit_selected_model(one, fs=FS, candidates=["N+X"])
    with pytest.raises(ImucharError, match="fs"):
        fit_selected_model(one, fs=0)
    with pytest.raises(ImucharError, match="AllanResult"):
        fit_selected_model(np.zeros(4), fs=FS)


# --------------------------------------------------------------------------- resolution


def test_resolution_of_a_quantized_accelerometer():
    """An accelerometer like the issue's: LSB 3.33 mg, noise about 1 LSB, a few levels; float noise is tolerated."""
    lsb = 3.33e-3 * 9.80665
    rng = np.random.default_rng(8)
    x = 9.81 + np.round(rng.normal(0, 1.0, 20_000)) * lsb
    x = x * (1 + 1e-15 * rng.standard_normal(x.size))  # rounding noise of a float pipeline
    res = detect_resolution(x, unit="m/s²")
    assert res.lsb == pytest.approx(lsb, rel=1e-6)
    assert 5 <= res.levels <= 15
    assert res.noise_to_lsb == pytest.approx(1.0, rel=0.15)
    assert res.warning and "N" in res.warning
    stored = detect_resolution(x.astype(np.float32), unit="m/s²")  # float32 storage of k·LSB + 9.81
    assert stored.lsb == pytest.approx(lsb, rel=1e-5) and stored.levels == res.levels
    fine = detect_resolution(np.round(rng.normal(0, 10, 20_000)) * 0.01, unit="deg/s")
    assert fine.lsb == pytest.approx(0.01, rel=1e-9) and fine.warning is None and fine.noise_to_lsb > 5
    gaps = detect_resolution(np.round(rng.normal(0, 10, 20_000)) * 2 * 0.004, unit="deg/s")  # only even codes used
    assert gaps.lsb == pytest.approx(0.008, rel=1e-9)


def test_continuous_data_have_no_lsb():
    res = detect_resolution(np.random.default_rng(9).standard_normal(5000), unit="deg/s")
    assert res.lsb is None and res.noise_to_lsb is None and res.levels == 5000
    assert detect_resolution(np.ones(10), unit="g").lsb is None
    with pytest.raises(ImucharError, match="at least 3"):
        detect_resolution([1.0], unit="g")


# --------------------------------------------------------------------------- outside references


@pytest.mark.slow
def test_nist_1000_point_set_is_white_frequency_noise():
    """NIST SP 1065's 1000-point set: uniform white FM, OADEV 0.2922 at τ = 1 s (published); the model is N alone."""
    path = SHARED / "nbs14_1000pt" / "nbs14_1000pt_frequency.txt"
    if not path.exists():
        pytest.skip(f"{path} not available")
    y = np.loadtxt(path, comments="#")
    result = allan_deviation(y, 1.0, taus="dense", noise_model="auto")
    model = fit_selected_model(result, fs=1.0, rate_unit="1")
    assert "N" in model.terms and not model.gauss_markov and "K" not in model.terms
    assert model.terms["N"].value == pytest.approx(0.2922319, rel=0.05)
    assert model.fit_quality.adequate


@pytest.mark.slow
def test_real_phone_gyro(samsung_gyro_rad_s):
    """Samsung S5 still on a table (real, 10 Hz, 6 h): the selected model's N agrees with the weighted fit within
    10 %.
    """
    gyro = np.degrees(samsung_gyro_rad_s[:, 0])
    result = allan_deviation(gyro, 10.0, taus="dense", noise_model="auto")
    model = fit_selected_model(result, fs=10.0)
    legacy = fit_noise_model(result, rate_unit="deg/s")
    assert model.terms["N"].value == pytest.approx(legacy["N"].value, rel=0.10)
    assert model.tau_range_s[0] > 2.5  # the decimation-filter hump is left out
    assert isinstance(model, NoiseModel) and model.candidates


def test_methods_note_carries_the_validation_table():
    from imuchar_helpers.analysis.noise_model import VALIDATION_PATH, methods_note

    note = methods_note()
    assert note.startswith("**Noise model.**")
    if VALIDATION_PATH.exists():
        assert "| case | term | selected | bias | spread | Whittle bound | 68 % coverage |" in note
    else:
        assert "make validate" in note


@pytest.mark.slow
def test_metrics_follow_the_metrics_schema():
    """to_metrics / to_dict give objects the project's metrics.json schema accepts ($defs noise_model, overbound,
    resolution).
    """
    jsonschema = pytest.importorskip("jsonschema")
    schema_path = Path(__file__).resolve().parents[2] / "imuchar_helpers" / "data" / "metrics.schema.json"
    if not schema_path.exists():
        pytest.skip("no metrics schema in this tree")
    schema = json.loads(schema_path.read_text(encoding="utf-8"))
    result, model = _fit(_rate(0.5, B=5.0 * DEG_H, gm=(10.0 * DEG_H, 20.0), seed=10))
    objects = {"noise_model": model.to_metrics(), "overbound": overbound(result, model).to_metrics(),
               "resolution": detect_resolution(np.round(_rate(0.01, seed=11) * 1e3) / 1e3, unit="deg/s").to_dict()}
    for name, obj in objects.items():
        jsonschema.validate(obj, {"$defs": schema["$defs"], "$ref": f"#/$defs/{name}"})


def test_an_unconstrained_interval_is_unbounded_not_an_overflow():
    """A Gauss-Markov τc the curve does not constrain has a log-scale spread beyond a float's range: its bound is inf
    (null in JSON).
    """
    import math

    from imuchar_helpers.analysis.noise_model.intervals import exp_or_inf

    assert exp_or_inf(1.0) == math.e
    assert exp_or_inf(800.0) == math.inf and 5.0 * exp_or_inf(-800.0) == 0.0


@pytest.mark.slow
def test_precision_limit_bounds_the_estimators_spread_and_grows_with_the_floor():
    """The Whittle bound on K: the fitted K's spread over 30 records is at or above it, and within 2× of it."""
    N, K, fs, hours = 0.15 / 60, 100.0 / 216000, FS, 0.5
    n = int(hours * 3600 * fs)
    ratios = []
    for seed in range(30):
        _, model = _fit(_rate(hours, N=N, K=K, seed=100 + seed), candidates=["N+K"])
        ratios.append(model.terms["K"].value / K)
    spread = float(np.std(np.log(ratios), ddof=1))
    bound = precision_limit(n, fs, N=N, K=K)["K"]
    assert 0.75 * bound <= spread <= 2.0 * bound, (spread, bound)
    # a flicker floor under the random walk hides part of it: the bound widens
    assert precision_limit(n, fs, N=N, B=20.0 * DEG_H, K=K)["K"] > 1.2 * bound
    with pytest.raises(ImucharError, match="at least one nonzero term"):
        precision_limit(n, fs)
