"""Lot statistics: the exact tolerance factor against published tables, its coverage by Monte Carlo, the robust
screen.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from imuchar_helpers.analysis.fleet import (
    MAD_TO_SIGMA,
    coverage_monte_carlo,
    lot_term,
    outlier_screen,
    robust_spread,
    screen_threshold,
    tolerance_factor,
    tolerance_interval,
)
from imuchar_helpers.errors import ImucharError

#: ISO 16269-6:2014 Annex F, two-sided factors for one sample (m = 1), (coverage, confidence): {n: k}.
#: The standard rounds up at the fourth decimal.
ISO_16269_6 = {
    (0.95, 0.90): {3: 6.8233, 9: 3.1323, 15: 2.7196, 30: 2.4166, 90: 2.1862, 400: 2.0569},  # Table F.2
    (0.90, 0.90): {2: 15.5124, 8: 2.7542, 16: 2.2537, 35: 1.9906, 100: 1.8232},  # Table F.1
    (0.99, 0.95): {3: 12.6472, 9: 4.6329, 35: 3.2762},  # Table F.6
    (0.95, 0.99): {2: 182.7201, 9: 4.5810, 40: 2.6836},  # Table F.8
}


@pytest.mark.parametrize("coverage, confidence, n, published",
                         [(p, g, n, k) for (p, g), table in ISO_16269_6.items() for n, k in table.items()])
def test_exact_factor_matches_iso_16269_6(coverage, confidence, n, published):
    k = tolerance_factor(n, coverage=coverage, confidence=confidence)
    assert math.ceil(k * 1e4 - 1e-6) / 1e4 == pytest.approx(published, abs=1e-9)


def test_howe_factor_matches_the_nist_handbook_example():
    # NIST/SEMATECH e-Handbook 7.2.6.3: N = 43, 90 % coverage, 99 % confidence, Howe's k2 = 2.2173.
    assert tolerance_factor(43, coverage=0.90, confidence=0.99, method="howe") == pytest.approx(2.2173, abs=5e-5)
    # ... and the exact factor is close to it but not equal (Howe is an approximation).
    exact = tolerance_factor(43, coverage=0.90, confidence=0.99)
    assert exact == pytest.approx(2.2173, rel=0.01) and abs(exact - 2.2173) > 1e-3


def test_approximations_are_within_a_percent_of_exact_from_nine_units():
    for n in (9, 15, 30, 90):
        exact = tolerance_factor(n)
        for method in ("howe", "guenther"):
            assert tolerance_factor(n, method=method) == pytest.approx(exact, rel=0.01), (n, method)
    # ... and Howe's is several per cent off for a lot of three.
    assert tolerance_factor(3, method="howe") / tolerance_factor(3) > 1.02


def test_factor_tends_to_the_normal_quantile():
    assert tolerance_factor(100000) == pytest.approx(1.959964, abs=0.01)
    assert tolerance_factor(10) > tolerance_factor(20) > tolerance_factor(50)


@pytest.mark.parametrize("bad", [dict(n=1), dict(n=2.5), dict(n=10, coverage=1.0), dict(n=10, confidence=0.0),
                                 dict(n=10, method="wald")])
def test_factor_rejects_bad_arguments(bad):
    n = bad.pop("n")
    with pytest.raises(ImucharError):
        tolerance_factor(n, **bad)


def test_tolerance_interval_confidence_by_monte_carlo():
    # 2000 normal lots of 20: the fraction whose interval holds >= 95 % of N(0,1) must be 90 % within 3 standard errors.
    result = coverage_monte_carlo(20, draws=2000, seed=1)
    assert abs(result["achieved_confidence"] - 0.90) < 3 * math.sqrt(0.9 * 0.1 / 2000), result
    howe_like = coverage_monte_carlo(5, draws=2000, seed=2)
    assert abs(howe_like["achieved_confidence"] - 0.90) < 3 * math.sqrt(0.9 * 0.1 / 2000), howe_like


def test_screened_interval_keeps_its_confidence_on_clean_lots():
    # The screen removes a clean unit rarely (alpha = 5 % per lot), so the interval's confidence barely moves.
    result = coverage_monte_carlo(20, draws=1000, screen=True, seed=3)
    assert result["screen_false_alarm"] == pytest.approx(0.05, abs=3 * math.sqrt(0.05 * 0.95 / 1000))
    assert result["achieved_confidence"] > 0.85


def test_screen_threshold_gives_its_false_alarm_rate():
    rng = np.random.default_rng(7)
    lots = rng.standard_normal((4000, 20))
    alarms = sum(bool(outlier_screen(x, alpha=0.05).outliers) for x in lots)
    assert alarms / 4000 == pytest.approx(0.05, abs=3 * math.sqrt(0.05 * 0.95 / 4000))
    # The fixed 3.5 cut of the modified z-score would be too strict a threshold at n = 20.
    assert screen_threshold(20, alpha=0.05) > 3.5


def test_one_noisy_unit_is_named_and_does_not_widen_the_interval():
    rng = np.random.default_rng(11)
    arw = 0.2 * np.exp(0.05 * rng.standard_normal(20))
    arw[7] *= 3.0
    units = [f"unit{i:02d}" for i in range(20)]
    term = lot_term(list(arw), units=units, scale="log")
    assert term.outliers == ("unit07",)
    assert "unit07" in term.outside
    assert term.interval.n == 19 and term.interval.upper < 0.3
    # Without the screen the noisy unit widens the interval (on the log scale) several times over.
    naive = tolerance_interval(arw, scale="log")
    assert math.log(naive.upper / naive.lower) > 4 * math.log(term.interval.upper / term.interval.lower)


def test_masking_two_noisy_units_are_both_named():
    rng = np.random.default_rng(12)
    x = rng.standard_normal(20)
    x[3], x[9] = 9.0, 9.5
    assert set(outlier_screen(x).outliers) == {3, 9}


def test_lot_term_handles_missing_and_tiny_lots():
    term = lot_term([1.0, None, 2.0], units=["a", "b", "c"])
    assert term.n_values == 2 and term.screen is None and term.interval is None and term.median == 1.5
    empty = lot_term([None, None], units=["a", "b"])
    assert empty.median is None and empty.outside == ()
    with pytest.raises(ImucharError):
        lot_term([1.0], units=["a", "b"])
    with pytest.raises(ImucharError):
        lot_term([1.0, -1.0, 2.0], units=["a", "b", "c"], scale="log")


def test_robust_spread_of_ties_falls_back_to_mean_deviation():
    spread = robust_spread([1.0, 1.0, 1.0, 1.0, 5.0])
    assert spread.median == 1.0 and spread.sigma == pytest.approx(math.sqrt(math.pi / 2) * 0.8)
    assert outlier_screen([2.0] * 10).outliers == ()


@settings(max_examples=40, deadline=None)
@given(st.lists(st.integers(-1000, 1000).map(lambda i: i / 8), min_size=3, max_size=40),
       st.sampled_from([0.25, 0.5, 2.0, 8.0]), st.integers(-100, 100).map(float))
def test_statistics_are_affine_equivariant(values, scale, shift):
    x = np.array(values)
    y = scale * x + shift
    a, b = robust_spread(x), robust_spread(y)
    assert b.median == pytest.approx(scale * a.median + shift, abs=1e-6 * (1 + abs(shift) + scale * np.abs(x).max()))
    assert b.sigma == pytest.approx(scale * a.sigma, rel=1e-6, abs=1e-9)
    if a.sigma > 1e-6 * (1 + np.abs(x).max()):
        assert outlier_screen(x).outliers == outlier_screen(y).outliers


def test_mad_constant():
    assert MAD_TO_SIGMA == pytest.approx(1.482602, abs=1e-6)


def test_a_term_few_units_resolve_gets_no_interval():
    values = [1.0, 1.1, 0.9, 1.05] + [None] * 16
    term = lot_term(values, units=[f"u{i}" for i in range(20)], scale="log", min_values=10)
    assert term.n_values == 4 and term.median == pytest.approx(1.025) and term.interval is None and term.screen is None
    assert lot_term(values, units=[f"u{i}" for i in range(20)], scale="log").interval.n == 4
