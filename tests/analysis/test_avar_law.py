"""The exact law of the overlapping Allan variance estimate (imuchar_helpers.analysis.avar_law).

Checked against what it does not compute itself: Greenhall's EDF
(allantools), the χ²_ν closed form, and Monte Carlo records.
"""

import allantools
import numpy as np
import pytest
import scipy.special

from imuchar_helpers.analysis import avar_law


@pytest.mark.parametrize("alpha", avar_law.LAW_ALPHAS)
@pytest.mark.parametrize("ratio", [2.2, 3.0, 5.0, 10.0, 30.0])
def test_weights_give_greenhall_edf(alpha, ratio):
    n = 20000
    m = int(n / ratio)
    lam = avar_law.weights(alpha, m, n + 1)
    assert lam.min() >= 0.0
    assert lam.sum() == pytest.approx(1.0)
    greenhall = allantools.edf_greenhall(alpha=alpha, d=2, m=m, N=n + 1, overlapping=True)
    assert avar_law.edf(lam) == pytest.approx(greenhall, rel=0.01)


@pytest.mark.parametrize("nu", [1, 2, 5, 40])
def test_frullani_integral_is_exact_for_chi2(nu):
    lam = np.full(nu, 1.0 / nu)
    assert avar_law.log_mean(lam) == pytest.approx(float(avar_law.chi2_log_bias(nu)), abs=1e-6)


def test_many_degrees_of_freedom_tend_to_the_chi2_value():
    n, m = 20000, 20000 // 40
    lam = avar_law.weights(0, m, n + 1)
    assert avar_law.log_bias(0, m, n + 1) == pytest.approx(float(avar_law.chi2_log_bias(avar_law.edf(lam))), abs=3e-3)


@pytest.mark.parametrize("alpha", [0, -2])
def test_log_mean_matches_monte_carlo_where_chi2_does_not(alpha):
    n, reps, m = 3000, 1500, 1000  # N/m = 3: ν ≈ 2.7 (white), 1.4 (random walk)
    rng = np.random.default_rng(7)
    y = rng.standard_normal((reps, n))
    if alpha == -2:
        y = np.cumsum(y, axis=1)
    x = np.concatenate([np.zeros((reps, 1)), np.cumsum(y, axis=1)], axis=1)
    d = x[:, 2 * m:] - 2.0 * x[:, m:-m] + x[:, :-2 * m]
    avar = (d**2).mean(axis=1)
    # E[σ̂²] is known exactly up to a constant: the same sum of expected squares for every record.
    truth = np.mean(avar)
    sample = np.log(avar / truth)
    se = sample.std() / np.sqrt(reps)
    exact = avar_law.log_bias(alpha, m, n + 1)
    chi2 = float(avar_law.chi2_log_bias(avar_law.edf(avar_law.weights(alpha, m, n + 1))))
    assert abs(sample.mean() - exact) < 3.0 * se + 0.01
    assert exact - chi2 > 0.08  # the reason for the exact law: χ² puts the mean shift too low
    assert abs(sample.mean() - chi2) > 3.0 * se


def test_no_second_difference_is_an_error():
    with pytest.raises(ValueError, match="no second difference"):
        avar_law.weights(0, 600, 1200)


def test_unknown_noise_type_is_an_error():
    with pytest.raises(ValueError, match="no law"):
        avar_law.weights(1, 100, 1001)


def test_chi2_log_bias_is_digamma_form():
    assert float(avar_law.chi2_log_bias(2.0)) == pytest.approx(float(scipy.special.digamma(1.0)))


@pytest.mark.slow
def test_the_law_does_not_depend_on_the_blas_thread_count():
    """A build gives the same bytes on any machine: the eigenvalues' last bits do not reach the value."""
    import os
    import subprocess
    import sys

    code = ("from imuchar_helpers.analysis import avar_law as L; "
            "print(' '.join(repr(L.log_bias(a, m, 13001)) for a in (0, -1, -2) for m in (400, 2000, 6000)))")
    here = " ".join(repr(avar_law.log_bias(a, m, 13001)) for a in (0, -1, -2) for m in (400, 2000, 6000))
    env = dict(os.environ, OMP_NUM_THREADS="1", OPENBLAS_NUM_THREADS="1", MKL_NUM_THREADS="1")
    one_thread = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True)
    assert one_thread.stdout.strip() == here
