"""The random and published terms of the gyro simulator, each drawn from its own seeded stream.

Part of the simulator in :mod:`imuchar_helpers.analysis.gyro_model` (its docstring describes the seeding and the
streamed path for long records): the streams (:func:`term_rng`), the published model's angle quantization,
Gauss-Markov processes and ramp (:class:`PublishedTerms`), and the per-block terms of a streamed stationary record
(:class:`StaticStreams`).
"""

from __future__ import annotations

import math

import numpy as np
from scipy import signal

from imuchar_helpers.analysis import noise
from imuchar_helpers.analysis.gyro_params import GyroParams

__all__ = ["TERM_STREAM", "PublishedTerms", "StaticStreams", "averaged_gauss_markov", "term_rng"]

#: The spawn key's first entry of each random term's stream.
TERM_STREAM = {"white": 0, "flicker": 1, "rrw": 2, "angle": 3, "gm": 4}


def term_rng(seed: int, term: str, axis: int, *more: int) -> np.random.Generator:
    """The generator of one random term of one axis: ``SeedSequence(seed, spawn_key=(term's stream, axis, *more))``."""
    return np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(TERM_STREAM[term], axis, *more)))


def averaged_gauss_markov(sigma: float, tau_c: float, step: float) -> tuple[float, float, float, float]:
    """(φ, θ, σ_e, σ_r) of a Gauss-Markov process averaged over each step, an ARMA(1,1).

    The ARMA(1,1) is y_k = φ y_{k−1} + e_k + θ e_{k−1}.
    The mean over a step h of a process with autocovariance σ² e^{−|t|/τc} has, with a = h/τc and φ = e^{−a},
    γ₀ = 2σ²(a − 1 + φ)/a² and γ_j = σ²(1 − φ)² φ^{j−1}/a² (j ≥ 1), the autocovariance of an ARMA(1,1) with that
    φ; w_k = y_k − φ y_{k−1} is then an MA(1) whose lag-0 and lag-1 covariances give θ (the invertible root) and
    σ_e². σ_r² = γ₀ − σ_e² is the variance of y's part that is independent of its own innovation, for a stationary
    start. For τc ≫ h the samples are nearly the process's point values (variance → σ², σ_e → 0; θ tends to
    2 − √3, the root of an averaged random walk); for τc ≪ h, white noise of variance 2σ²τc/h.
    """
    a = step / tau_c
    phi = math.exp(-a)
    one_minus_phi = -math.expm1(-a)
    gamma0 = 2.0 * sigma**2 * (a + math.expm1(-a)) / a**2
    gamma1 = sigma**2 * one_minus_phi**2 / a**2
    g0 = gamma0 * (1.0 + phi * phi) - 2.0 * phi * gamma1
    g1 = gamma1 - phi * gamma0
    rho = g1 / g0 if g0 > 0 else 0.0
    if abs(rho) < 1e-12:
        theta, var_e = 0.0, g0
    else:
        rho = max(min(rho, 0.5), -0.5)
        theta = (1.0 - math.sqrt(max(1.0 - 4.0 * rho * rho, 0.0))) / (2.0 * rho)
        var_e = g1 / theta
    return phi, theta, math.sqrt(max(var_e, 0.0)), math.sqrt(max(gamma0 - var_e, 0.0))


class PublishedTerms:
    """The terms of the published model beyond white, flicker and random walk, for one axis, drawn block by block.

    * angle quantization Q: white angle noise θ of standard deviation Q per sample, the rate its difference
      times fs (σ²(τ) = 3Q²/τ², IEEE 952 C.1.1); one draw ahead carried between blocks;
    * Gauss-Markov processes (σ, τc): each output sample is the process's mean over its sampling interval
      (a rate gyro's output is an averaged rate), exactly: :func:`averaged_gauss_markov`'s ARMA(1,1), started
      stationary, its state carried between blocks. Its Allan variance is then the continuous closed form
      the Allan chapter fits at every τ ≥ 1/fs, whatever τc, a τc below the sample interval included;
    * rate ramp R: R·(t − T/2), deterministic, so the record mean is unchanged.

    Each process draws from its own stream, so the record does not depend on the block size.
    """

    def __init__(self, params: GyroParams, axis: int, n: int, fs: float, seed: int):
        self.fs, self.n = fs, n
        self.q = float(params.quantization_deg[axis])
        self.ramp = float(params.rate_ramp_deg_s2[axis])
        self.q_rng = term_rng(seed, "angle", axis) if self.q > 0 else None
        self.q_last = None
        self.gm = [(*averaged_gauss_markov(sigma, tau_c, 1.0 / fs), term_rng(seed, "gm", axis, g))
                   for g, (sigma, tau_c) in enumerate(params.gauss_markov[axis]) if sigma > 0]
        self.gm_state = [None] * len(self.gm)  # (y, e) of the last sample

    @property
    def active(self) -> bool:
        """True when any term is switched on (quantization, a Gauss-Markov process or a rate ramp)."""
        return self.q > 0 or bool(self.gm) or self.ramp != 0

    def take(self, start: int, m: int) -> dict[str, np.ndarray]:
        """The next ``m`` samples (from sample ``start``) of each active term, deg/s."""
        out = {}
        if self.q_rng is not None:
            fresh = self.q * self.q_rng.standard_normal(m + (1 if self.q_last is None else 0))
            angle = fresh if self.q_last is None else np.concatenate([[self.q_last], fresh])
            self.q_last = float(angle[-1])
            out["angle_quantization"] = np.diff(angle) * self.fs
        if self.gm:
            total = np.zeros(m)
            for g, (phi, theta, sd_e, sd_rest, rng) in enumerate(self.gm):
                if self.gm_state[g] is None:  # stationary start: y₋₁ = e₋₁ + r, r independent of e₋₁
                    e_prev = sd_e * rng.standard_normal()
                    y_prev = e_prev + sd_rest * rng.standard_normal()
                else:
                    y_prev, e_prev = self.gm_state[g]
                e = sd_e * rng.standard_normal(m)
                drive = e.copy()
                drive[0] += theta * e_prev
                drive[1:] += theta * e[:-1]
                part, _ = signal.lfilter([1.0], [1.0, -phi], drive, zi=[phi * y_prev])
                self.gm_state[g] = (float(part[-1]), float(e[-1]))
                total += part
            out["gauss_markov"] = total
        if self.ramp != 0:
            out["ramp"] = self.ramp * ((np.arange(start, start + m) - 0.5 * (self.n - 1)) / self.fs)
        return out


class StaticStreams:
    """Every random and published term of a stationary record's ``columns``, drawn block by block.

    The streamed path of :meth:`~imuchar_helpers.analysis.gyro_simulation.GyroModel.simulate_static`: white noise
    and the rate random walk come from the whole-array path's streams in its order, so without flicker the record
    is bit for bit the same; the flicker from :class:`~imuchar_helpers.analysis.noise.FlickerStream`, whose sums
    per column (``flicker_sums``) give the record mean removed afterwards.
    """

    def __init__(self, params: GyroParams, n: int, fs: float, seed: int, columns: list):
        self.fs, self.columns = fs, columns
        density, flicker, walk = params.noise_density_deg_rt_s, params.bias_instability_deg_s, params.rrw_deg_s_rt_s
        self.density, self.walk = density, walk
        self.white_rng = {c: term_rng(seed, "white", c) for c in columns if density[c] > 0}
        self.flicker_streams = {c: noise.FlickerStream(fs, float(flicker[c]), n, rng=term_rng(seed, "flicker", c))
                                for c in columns if flicker[c] > 0}
        self.walk_rng = {c: term_rng(seed, "rrw", c) for c in columns if walk[c] > 0}
        self.walk_carry = {c: 0.0 for c in self.walk_rng}
        self.published = {c: terms for c in columns if (terms := PublishedTerms(params, c, n, fs, seed)).active}
        self.walk_first = {}
        self.flicker_sums = np.zeros(len(columns))

    def add(self, analog: np.ndarray, start: int, m: int) -> None:
        """Add the terms of samples ``start``..``start + m − 1`` into ``analog`` (m × len(columns)), deg/s."""
        fs = self.fs
        # the terms in the whole-array path's order (white, flicker, rrw), each axis from its own stream
        for i, c in enumerate(self.columns):
            if c in self.white_rng:
                analog[:, i] += noise.white_noise(m, fs, float(self.density[c]), rng=self.white_rng[c])
        for i, c in enumerate(self.columns):
            if c in self.flicker_streams:
                samples = self.flicker_streams[c].take(m)
                self.flicker_sums[i] += float(samples.sum())
                analog[:, i] += samples
        for i, c in enumerate(self.columns):
            if c in self.walk_rng:
                steps = self.walk[c] / np.sqrt(fs) * self.walk_rng[c].standard_normal(m)
                self.walk_first.setdefault(c, float(steps[0]))
                running = np.empty(m + 1)
                running[0] = self.walk_carry[c]
                running[1:] = steps
                np.cumsum(running, out=running)  # the whole record's cumsum, one block at a time
                self.walk_carry[c] = float(running[-1])
                analog[:, i] += running[1:] - self.walk_first[c]
        for i, c in enumerate(self.columns):
            if c in self.published:
                for samples in self.published[c].take(start, m).values():
                    analog[:, i] += samples
