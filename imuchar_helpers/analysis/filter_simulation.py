"""The round trip that proves each export's convention: simulate samples the way the program reads its fields,
measure them back.

For each program of :mod:`imuchar_helpers.analysis.filter_conventions`,
:func:`simulate_fields` draws the rate samples that program's process model
implies from the numbers in its fields (continuous densities discretised at its
rate, per-step standard deviations, per-sample variances, a midpoint step of two
samples, a Gauss-Markov recursion), and :func:`fit_terms` reads N and K (and a
Gauss-Markov σ) back from their overlapping Allan deviation
(:func:`imuchar_helpers.analysis.allan.allan_deviation`). A field written with a
wrong √f or a variance in place of a standard deviation cannot survive it.

Example
-------
>>> import numpy as np
>>> from imuchar_helpers.analysis.filter_conventions import SensorNoise, program_fields
>>> gyro = SensorNoise("gyro", white=1e-3, walk=2e-5)
>>> fields = program_fields("px4", gyro, None, 100.0)
>>> x = simulate_fields("px4", fields, "gyro", 100.0, 2**18, np.random.default_rng(1))
>>> n, k = fit_terms(x, 100.0)[:2]
>>> bool(abs(n / 1e-3 - 1) < 0.05)
True
"""

from __future__ import annotations

import math

import numpy as np
import scipy.optimize

from imuchar_helpers.analysis.allan import allan_deviation
from imuchar_helpers.analysis.filter_conventions import MGAL, RAD_TO_DEG, Field
from imuchar_helpers.analysis.noise_model import gauss_markov_avar
from imuchar_helpers.errors import ImucharError

__all__ = ["simulate_fields", "simulate_noise", "fit_terms"]


def _roles(fields: list[Field], sensor: str) -> dict[str, float]:
    out = {}
    for field in fields:
        if field.role and field.value is not None and field.sensor in (sensor, ""):
            out[field.role] = float(field.value)
        if field.role == "gm_tau" and field.value is not None:
            out["gm_tau"] = float(field.value)
    return out


def _walk_path(step_std: float, n: int, rng) -> np.ndarray:
    return np.cumsum(step_std * rng.standard_normal(n)) if step_std > 0 else np.zeros(n)


def simulate_noise(n: int, rate_hz: float, rng, *, white_std: float, walk_step_std: float = 0.0, gm_sigma: float = 0.0,
                   gm_tau_s: float = 0.0, gm_exact: bool = True, midpoint: bool = False) -> np.ndarray:
    """``n`` rate samples at ``rate_hz``: white (per-sample std), a random-walk bias (per-step std)
    and a Gauss-Markov bias.

    ``midpoint=True`` makes each sample the mean of two independent draws of std
    ``white_std`` (VINS's midpoint step). ``gm_exact`` chooses the exact AR(1)
    discretisation, else the first-order one KF-GINS uses (Φ = 1 − dt/τc, Qd = 2σ²/τc·dt).
    """
    if midpoint:
        x = white_std * 0.5 * (rng.standard_normal(n) + rng.standard_normal(n))
    else:
        x = white_std * rng.standard_normal(n)
    x += _walk_path(walk_step_std, n, rng)
    if gm_sigma > 0 and gm_tau_s > 0:
        import scipy.signal

        dt = 1.0 / rate_hz
        if gm_exact:
            phi = math.exp(-dt / gm_tau_s)
            q = gm_sigma * math.sqrt(1.0 - phi * phi)
        else:
            phi = 1.0 - dt / gm_tau_s
            q = math.sqrt(2.0 * gm_sigma**2 / gm_tau_s * dt)
        drive = q * rng.standard_normal(n)
        drive[0] = gm_sigma * rng.standard_normal()
        x += scipy.signal.lfilter([1.0], [1.0, -phi], drive)
    return x


def simulate_fields(program: str, fields: list[Field], sensor: str, rate_hz: float, n: int, rng) -> np.ndarray:
    """Rate samples (SI) of ``sensor`` as ``program``'s process model reads its ``fields`` at ``rate_hz``.

    Parameters
    ----------
    program : str
        A key of :data:`~imuchar_helpers.analysis.filter_conventions.PROGRAMS`.
    fields : list of Field
        From :func:`~imuchar_helpers.analysis.filter_conventions.program_fields` (or altered, to test a wrong one).
    sensor : {"gyro", "accel"}
    rate_hz : float
        The rate the program discretises at (its IMU rate, or its filter rate).
    n : int
        Number of samples.
    rng : numpy.random.Generator
    """
    v = _roles(fields, sensor)
    if "white" not in v:
        raise ImucharError(f"simulate_fields({program!r}): no white-noise field for the {sensor}")
    f = float(rate_hz)
    white, walk = v["white"], v.get("walk", 0.0)
    if program in ("kalibr", "orbslam3", "okvis"):  # continuous densities: σ_d = N·√f, σ_bd = K/√f
        return simulate_noise(n, f, rng, white_std=white * math.sqrt(f), walk_step_std=walk / math.sqrt(f))
    if program == "gtsam":  # continuous covariances: Σ/dt per sample, Σ_b·dt per step
        return simulate_noise(n, f, rng, white_std=math.sqrt(white * f), walk_step_std=math.sqrt(walk / f))
    if program == "vins":  # two end samples of std gyr_n per midpoint step; bias moves dt·gyr_w per step
        return simulate_noise(n, f, rng, white_std=white, walk_step_std=walk / f, midpoint=True)
    if program in ("px4", "ardupilot"):  # (dt·σ)² on the angle per step; (dt·q)² on the bias per step
        return simulate_noise(n, f, rng, white_std=white, walk_step_std=walk / f)
    if program == "ros":  # a per-message variance
        return simulate_noise(n, f, rng, white_std=math.sqrt(white))
    if program in ("matlab_factor", "matlab_ins"):  # per-sample variances
        return simulate_noise(n, f, rng, white_std=math.sqrt(white), walk_step_std=math.sqrt(walk))
    # arw deg/√hr, vrw m/s/√hr; GM std deg/hr or mGal, corrtime hr; KF-GINS's first-order recursion
    if program == "kfgins":
        density = white / 60.0 / (RAD_TO_DEG if sensor == "gyro" else 1.0)
        sigma = v.get("gm_sigma", 0.0) / (RAD_TO_DEG * 3600.0) if sensor == "gyro" else v.get("gm_sigma", 0.0) * MGAL
        return simulate_noise(n, f, rng, white_std=density * math.sqrt(f), gm_sigma=sigma,
                              gm_tau_s=v.get("gm_tau", 0.0) * 3600.0, gm_exact=False)
    raise ImucharError(f"simulate_fields: unknown program {program!r}")


def fit_terms(x: np.ndarray, rate_hz: float, *, gm_tau_s: float | None = None) -> tuple[float, float, float]:
    """(N, K, σ_GM) read back from the overlapping Allan deviation of ``x`` (octave τ).

    Weighted non-negative least squares of σ²(τ) = N²/τ + K²τ/3 [+ σ²·gm(τ; τc)] on the
    relative residual, each τ weighted by its equivalent degrees of freedom; the
    Gauss-Markov shape is included only where its τc is given (known from the fields).
    """
    result = allan_deviation(np.asarray(x, dtype=float), rate_hz, taus="octave")
    tau, avar, edf = result.tau_s, result.adev**2, np.asarray(result.edf, dtype=float)
    keep = np.isfinite(edf) & (edf >= 2.0) & (avar > 0)
    tau, avar, edf = tau[keep], avar[keep], edf[keep]
    shapes = [1.0 / tau, tau / 3.0]
    if gm_tau_s:
        shapes.append(np.asarray(gauss_markov_avar(tau, 1.0, gm_tau_s)))
    weight = np.sqrt(edf)
    a = np.column_stack([s / avar * weight for s in shapes])
    coef, _ = scipy.optimize.nnls(a, weight)
    coef = np.sqrt(np.maximum(coef, 0.0))
    return float(coef[0]), float(coef[1]), float(coef[2]) if gm_tau_s else 0.0
