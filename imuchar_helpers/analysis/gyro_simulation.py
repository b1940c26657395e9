"""The gyro simulator: :class:`GyroModel` and the record it makes, :class:`SimulatedGyro`.

The chain, the discretisation, the streamed path for long records and the
seeding are described in :mod:`imuchar_helpers.analysis.gyro_model`, which
re-exports every public name here.
"""

from __future__ import annotations

import math
import os
import tempfile
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, replace
from types import MappingProxyType

import numpy as np
import pandas as pd
from scipy import signal

from imuchar_helpers.analysis import noise
from imuchar_helpers.analysis.gyro_effects import _DISCRETIZATIONS, _positive, discretize_dynamics, quantize, saturate
from imuchar_helpers.analysis.gyro_params import GyroParams
from imuchar_helpers.errors import ImucharError
from imuchar_helpers.units import AXES

__all__ = ["STREAM_ABOVE_SAMPLES", "STREAM_BLOCK", "GyroModel", "SimulatedGyro"]

_TERM_STREAM = {"white": 0, "flicker": 1, "rrw": 2, "angle": 3, "gm": 4}

#: Rows per block of the quantizer and saturation pass (elementwise, so blocks change nothing).
_OUTPUT_BLOCK = 1 << 18
#: Stationary records longer than this (samples), without components, are simulated block by block into a scratch file.
STREAM_ABOVE_SAMPLES = 1 << 22
#: Rows per block of the streamed simulation (8 MiB per axis).
STREAM_BLOCK = 1 << 20


# --------------------------------------------------------------------------- helpers


def _rate_array(values, name: str, n: int | None = None) -> np.ndarray:
    arr = np.asarray(values, dtype=float)
    if arr.ndim != 2 or arr.shape[1] != 3:
        raise ImucharError(f"{name} must be an n×3 array (columns x, y, z), got shape {arr.shape}")
    if n is not None and arr.shape[0] != n:
        raise ImucharError(f"{name} has {arr.shape[0]} rows but true_rate has {n}; give one row per sample")
    if not np.all(np.isfinite(arr)):
        bad = int(np.argwhere(~np.isfinite(arr))[0][0])
        raise ImucharError(f"{name} row {bad} is not finite; remove or fill the gap before simulating")
    return arr


def _frozen(arr: np.ndarray) -> np.ndarray:
    arr = np.ascontiguousarray(arr)
    arr.setflags(write=False)
    return arr


def _rng(seed: int, term: str, axis: int, *more: int) -> np.random.Generator:
    return np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(_TERM_STREAM[term], axis, *more)))


def _averaged_gauss_markov(sigma: float, tau_c: float, step: float) -> tuple[float, float, float, float]:
    """(φ, θ, σ_e, σ_r): the ARMA(1,1) y_k = φ y_{k−1} + e_k + θ e_{k−1} of a Gauss-Markov process averaged over each step.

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


class _PublishedTerms:
    """The terms of the published model beyond white, flicker and random walk, for one axis, drawn block by block.

    * angle quantization Q: white angle noise θ of standard deviation Q per sample, the rate its difference
      times fs (σ²(τ) = 3Q²/τ², IEEE 952 C.1.1); one draw ahead carried between blocks;
    * Gauss-Markov processes (σ, τc): each output sample is the process's mean over its sampling interval
      (a rate gyro's output is an averaged rate), exactly: :func:`_averaged_gauss_markov`'s ARMA(1,1), started
      stationary, its state carried between blocks. Its Allan variance is then the continuous closed form
      the Allan chapter fits at every τ ≥ 1/fs, whatever τc, a τc below the sample interval included;
    * rate ramp R: R·(t − T/2), deterministic, so the record mean is unchanged.

    Each process draws from its own stream, so the record does not depend on the block size.
    """

    def __init__(self, params: GyroParams, axis: int, n: int, fs: float, seed: int):
        self.fs, self.n = fs, n
        self.q = float(params.quantization_deg[axis])
        self.ramp = float(params.rate_ramp_deg_s2[axis])
        self.q_rng = _rng(seed, "angle", axis) if self.q > 0 else None
        self.q_last = None
        self.gm = [(*_averaged_gauss_markov(sigma, tau_c, 1.0 / fs), _rng(seed, "gm", axis, g))
                   for g, (sigma, tau_c) in enumerate(params.gauss_markov[axis]) if sigma > 0]
        self.gm_state = [None] * len(self.gm)  # (y, e) of the last sample

    @property
    def active(self) -> bool:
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


def _check_seed(seed) -> int:
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ImucharError(f"seed must be a non-negative integer, got {seed!r}; pass e.g. seed=0")
    return int(seed)


def _columns(axes) -> list:
    chosen = [axes] if isinstance(axes, str) else list(axes)
    if not chosen or any(a not in AXES for a in chosen) or len(set(chosen)) != len(chosen):
        raise ImucharError(f"axes={axes!r}: give distinct axes among {', '.join(AXES)}, e.g. ('x',)")
    return [AXES.index(a) for a in chosen]


def _n_samples(duration_s: float, fs: float) -> int:
    duration_s = _positive(duration_s, "duration_s")
    n = int(round(duration_s * fs))
    if n < 2:
        raise ImucharError(f"duration_s={duration_s} at fs={fs} Hz gives {n} samples; simulate at least 2")
    return n


def _output_stage(params, analog: np.ndarray) -> np.ndarray:
    """The digital output of an analog rate block: quantized to the LSB, then clipped to the range."""
    return saturate(quantize(analog, params.resolution_deg_s), params.range_deg_s, resolution_deg_s=params.resolution_deg_s)


def _scratch_array(shape, scratch_dir) -> np.ndarray:
    """A float64 array of ``shape`` in a memory-mapped ``.npy`` scratch file, unlinked at once (Linux keeps the mapping)."""
    handle, path = tempfile.mkstemp(prefix="imuchar-sim-", suffix=".npy", dir=scratch_dir)
    os.close(handle)
    try:
        return np.lib.format.open_memmap(path, mode="w+", dtype=np.float64, shape=shape)
    finally:
        try:
            os.unlink(path)
        except OSError:  # pragma: no cover - a platform that keeps open files: left to the temp folder's cleaning
            pass


# --------------------------------------------------------------------------- simulation


@dataclass(frozen=True, eq=False)
class SimulatedGyro:
    """A simulated gyro record.

    Attributes
    ----------
    time_s : (n,) numpy.ndarray
        Sample times, s, from 0 at 1/fs spacing.
    rate_deg_s : (n, k) numpy.ndarray
        Gyro output, one column per axis of ``axes`` (x, y, z unless fewer
        were asked for), deg/s, quantized and saturated; a read-only
        memory-mapped scratch array for a long streamed record.
    fs_hz : float
        Sampling rate, Hz.
    seed : int
        The seed that reproduces the record.
    params : GyroParams
        The parameters simulated.
    discretization : str
        How H(s) was discretised ("none" without dynamics).
    components_deg_s : mapping of str to (n, 3) numpy.ndarray
        The parts of the output before quantization, deg/s: ``"rate_path"``
        (true rate through scale/cross coupling and dynamics), ``"bias"``,
        ``"white"``, ``"flicker"``, ``"rrw"``, ``"angle_quantization"``,
        ``"gauss_markov"``, ``"ramp"`` (each present only when on) and
        ``"analog"`` (their sum). Empty when ``keep_components=False``.
    axes : tuple of str
        The axes of ``rate_deg_s``'s columns.
    """

    time_s: np.ndarray
    rate_deg_s: np.ndarray
    fs_hz: float
    seed: int
    params: GyroParams
    discretization: str
    components_deg_s: Mapping[str, np.ndarray] = field(default_factory=dict)
    axes: tuple = AXES

    @property
    def n_samples(self) -> int:
        """Number of samples."""
        return int(self.rate_deg_s.shape[0])

    @property
    def duration_s(self) -> float:
        """Record length n/fs, s."""
        return self.n_samples / self.fs_hz

    def to_frame(self) -> pd.DataFrame:
        """The record as columns ``time_s``, ``gyro_x_deg_s``, ``gyro_y_deg_s``, ``gyro_z_deg_s``."""
        data = {"time_s": np.array(self.time_s)}
        for i, axis in enumerate(self.axes):
            data[f"gyro_{axis}_deg_s"] = np.array(self.rate_deg_s[:, i])
        return pd.DataFrame(data)


@dataclass(frozen=True)
class GyroModel:
    """The simulator. See :mod:`imuchar_helpers.analysis.gyro_model` for the chain and its choices.

    Parameters
    ----------
    params : GyroParams
        Sensor error parameters.
    discretization : {"zoh", "foh", "bilinear"}
        How H(s) is discretised (default ``"zoh"``; see :func:`discretize_dynamics`).
    initial_state : {"steady", "rest"}
        ``"steady"`` (default) starts the dynamics in steady state with the
        first input sample, so a record that starts in motion has no start-up
        transient; ``"rest"`` starts from zero state like a Simulink Transfer
        Fcn block. Identical when the first true rate is zero.
    """

    params: GyroParams
    discretization: str = "zoh"
    initial_state: str = "steady"

    def __post_init__(self):
        if not isinstance(self.params, GyroParams):
            raise ImucharError(f"GyroModel needs a GyroParams, got {type(self.params).__name__}")
        if self.discretization not in _DISCRETIZATIONS:
            raise ImucharError(f"unknown discretization {self.discretization!r}; use one of {', '.join(_DISCRETIZATIONS)}")
        if self.initial_state not in ("steady", "rest"):
            raise ImucharError(f"unknown initial_state {self.initial_state!r}; use 'steady' or 'rest'")

    def filter_coefficients(self, fs: float):
        """``(b, a)`` of the discretised dynamics at ``fs`` Hz, or ``None`` without dynamics."""
        p = self.params
        if p.natural_frequency_hz is None:
            return None
        return discretize_dynamics(p.natural_frequency_hz, p.damping, fs, method=self.discretization)

    def simulate(
        self, true_rate, fs: float, *, seed: int, accel=None, temperature_c=None, keep_components: bool = True
    ) -> SimulatedGyro:
        """Simulate the gyro output for a true rate.

        Parameters
        ----------
        true_rate : (n, 3) array_like
            True body rate, deg/s, one row per sample at ``fs``.
        fs : float
            Sampling (update) rate, Hz.
        seed : int
            Non-negative seed; the same seed gives the same record.
        accel : (n, 3) array_like, optional
            Specific force at the gyro, m/s², for the g-sensitive bias. ``None``
            means zero (the g-sensitive term is off).
        temperature_c : float or (n,) array_like, optional
            Sensor temperature, °C, for the temperature bias. ``None`` means the
            reference temperature (the term is off).
        keep_components : bool
            Keep the per-term components (memory: one n×3 array per active term).

        Returns
        -------
        SimulatedGyro
            Output in deg/s with its components.

        Examples
        --------
        >>> from imuchar_helpers.analysis.gyro_model import GyroModel, GyroParams
        >>> import numpy as np
        >>> model = GyroModel(GyroParams(arw_deg_rt_hr=0.2, range_deg_s=150.0))
        >>> sim = model.simulate(np.zeros((2000, 3)), 20.0, seed=1)
        >>> sim.rate_deg_s.shape
        (2000, 3)
        """
        fs = _positive(fs, "fs")
        seed = _check_seed(seed)
        rate = _rate_array(true_rate, "true_rate")
        n = rate.shape[0]
        if n < 2:
            raise ImucharError(f"true_rate has {n} rows; simulate at least 2 samples")
        p = self.params
        components: dict[str, np.ndarray] = {}

        # scale factor / cross coupling, then the sensor dynamics, per axis along time
        scale = np.asarray(p.scale_cross)
        # copy in the identity case so the read-only component never aliases the caller's array
        rate_path = rate.copy() if np.array_equal(scale, np.eye(3)) else rate @ scale.T
        coeffs = self.filter_coefficients(fs)
        if coeffs is not None:
            b, a = coeffs
            zi = np.zeros((max(len(a), len(b)) - 1, 3))
            if self.initial_state == "steady":
                zi = np.outer(signal.lfilter_zi(b, a), rate_path[0])
            rate_path, _ = signal.lfilter(b, a, rate_path, axis=0, zi=zi)
        # Without the components kept, every term is added into one n×3 buffer and the output overwrites it
        # block by block: one full-length array instead of one per term (the same sums, in the same order).
        if keep_components:
            components["rate_path"] = rate_path
        analog = np.array(rate_path, dtype=float, copy=True) if keep_components else np.asarray(rate_path, dtype=float)

        bias = self._bias(n, accel, temperature_c)
        if bias is not None:
            components["bias"] = bias
            analog += bias
        del bias

        for term, coefficient, generator in (
            ("white", p.noise_density_deg_rt_s, noise.white_noise),
            ("flicker", p.bias_instability_deg_s, noise.flicker_noise),
            ("rrw", p.rrw_deg_s_rt_s, noise.random_walk_noise),
        ):
            if not np.any(coefficient > 0):
                continue
            part = np.zeros((n, 3)) if keep_components else None
            for axis in range(3):
                if coefficient[axis] > 0:
                    samples = generator(n, fs, float(coefficient[axis]), rng=_rng(seed, term, axis))
                    if part is None:
                        analog[:, axis] += samples
                    else:
                        part[:, axis] = samples
                    del samples
            if part is not None:
                components[term] = part
                analog += part

        published = [_PublishedTerms(p, axis, n, fs, seed) for axis in range(3)]
        for axis, terms in enumerate(published):
            if not terms.active:
                continue
            for name, samples in terms.take(0, n).items():
                if keep_components:
                    part = components.get(name)
                    if part is None:
                        part = components[name] = np.zeros((n, 3))
                    part[:, axis] = samples
                analog[:, axis] += samples
            del samples

        output = analog if not keep_components else np.empty_like(analog)
        for start in range(0, n, _OUTPUT_BLOCK):
            block = slice(start, start + _OUTPUT_BLOCK)
            output[block] = _output_stage(p, analog[block])
        if keep_components:
            components["analog"] = analog
        kept = {k: _frozen(v) for k, v in components.items()} if keep_components else {}
        return SimulatedGyro(
            time_s=_frozen(np.arange(n) / fs),
            rate_deg_s=_frozen(output),
            fs_hz=fs,
            seed=seed,
            params=p,
            discretization="none" if coeffs is None else self.discretization,
            components_deg_s=MappingProxyType(kept),
        )

    def simulate_static(
        self, duration_s: float, fs: float, *, seed: int, accel=None, temperature_c=None, keep_components: bool = True,
        axes: Sequence[str] = AXES, stream_above: int = STREAM_ABOVE_SAMPLES, block_rows: int = STREAM_BLOCK,
        scratch_dir=None,
    ) -> SimulatedGyro:
        """Simulate a stationary record (true rate zero) of ``duration_s`` seconds at ``fs`` Hz.

        ``accel`` may be a 3-vector (constant specific force, m/s², e.g. gravity
        ``(0, 0, 9.80665)`` on a flat table) or an n×3 array.

        Parameters
        ----------
        axes : sequence of str
            The axes to return (of x, y, z); each axis's noise is its own stream, so
            an axis comes out the same whichever others are asked for.
        stream_above : int
            Without components, a record of more samples than this is simulated block by block into a
            memory-mapped scratch file (see :mod:`~imuchar_helpers.analysis.gyro_model`, "Long records"); tests pass a small value.
        block_rows : int
            Rows per block of the streamed path (the record does not depend on it).
        scratch_dir : str or os.PathLike, optional
            Folder of the streamed path's scratch files (default: the system's temp folder).
        """
        fs = _positive(fs, "fs")
        n = _n_samples(duration_s, fs)
        columns = _columns(axes)
        if accel is not None:
            accel = np.asarray(accel, dtype=float)
            if accel.shape == (3,):
                accel = np.broadcast_to(accel, (n, 3))
        if not keep_components and n > int(stream_above):
            return self._simulate_static_streamed(n, fs, _check_seed(seed), accel, temperature_c, columns,
                                                  int(block_rows), scratch_dir)
        sim = self.simulate(
            np.zeros((n, 3)), fs, seed=seed, accel=accel, temperature_c=temperature_c, keep_components=keep_components
        )
        if columns == [0, 1, 2]:
            return sim
        return replace(sim, rate_deg_s=_frozen(sim.rate_deg_s[:, columns]), axes=tuple(AXES[c] for c in columns),
                       components_deg_s=MappingProxyType({k: _frozen(v[:, columns]) for k, v in sim.components_deg_s.items()}))

    def _simulate_static_streamed(self, n: int, fs: float, seed: int, accel, temperature_c, columns: list,
                                  block_rows: int, scratch_dir) -> SimulatedGyro:
        """The stationary record block by block into memory-mapped scratch arrays (see "Long records")."""
        if block_rows < 1:
            raise ImucharError(f"block_rows must be at least 1, got {block_rows}")
        p = self.params
        if accel is not None and accel.shape != (n, 3):
            raise ImucharError(f"accel must be a 3-vector or an n×3 array with n = {n}, got shape {accel.shape}")
        temp = None if temperature_c is None else np.asarray(temperature_c, dtype=float)
        if temp is not None and temp.ndim and temp.shape != (n,):
            raise ImucharError(f"temperature_c must be a finite scalar or {n} values (one per sample), got shape {temp.shape}")
        density, flicker, walk = p.noise_density_deg_rt_s, p.bias_instability_deg_s, p.rrw_deg_s_rt_s
        white_rng = {c: _rng(seed, "white", c) for c in columns if density[c] > 0}
        flicker_streams = {c: noise.FlickerStream(fs, float(flicker[c]), n, rng=_rng(seed, "flicker", c))
                           for c in columns if flicker[c] > 0}
        walk_rng = {c: _rng(seed, "rrw", c) for c in columns if walk[c] > 0}
        walk_carry = {c: 0.0 for c in walk_rng}
        published = {c: terms for c in columns if (terms := _PublishedTerms(p, c, n, fs, seed)).active}
        walk_first = {}
        flicker_sums = np.zeros(len(columns))
        output = _scratch_array((n, len(columns)), scratch_dir)
        time_s = _scratch_array((n,), scratch_dir)

        for start in range(0, n, block_rows):
            m = min(block_rows, n - start)
            rows = slice(start, start + m)
            time_s[rows] = np.arange(start, start + m) / fs
            analog = np.zeros((m, len(columns)))
            bias = self._bias(m, None if accel is None else accel[rows], None if temp is None else (temp if not temp.ndim else temp[rows]))
            if bias is not None:
                analog += bias[:, columns]
            del bias
            # the terms in the whole-array path's order (white, flicker, rrw), each axis from its own stream
            for i, c in enumerate(columns):
                if c in white_rng:
                    analog[:, i] += noise.white_noise(m, fs, float(density[c]), rng=white_rng[c])
            for i, c in enumerate(columns):
                if c in flicker_streams:
                    samples = flicker_streams[c].take(m)
                    flicker_sums[i] += float(samples.sum())
                    analog[:, i] += samples
            for i, c in enumerate(columns):
                if c in walk_rng:
                    steps = walk[c] / np.sqrt(fs) * walk_rng[c].standard_normal(m)
                    walk_first.setdefault(c, float(steps[0]))
                    running = np.empty(m + 1)
                    running[0] = walk_carry[c]
                    running[1:] = steps
                    np.cumsum(running, out=running)  # the whole record's cumsum, one block at a time
                    walk_carry[c] = float(running[-1])
                    analog[:, i] += running[1:] - walk_first[c]
            for i, c in enumerate(columns):
                if c in published:
                    for samples in published[c].take(start, m).values():
                        analog[:, i] += samples
            output[rows] = analog if flicker_streams else _output_stage(p, analog)
        if flicker_streams:  # the flicker generator's record mean is removed, as flicker_noise does
            mean = flicker_sums / n
            for start in range(0, n, block_rows):
                rows = slice(start, start + block_rows)
                output[rows] = _output_stage(p, output[rows] - mean)
        output.flush()
        output.flags.writeable = False
        time_s.flags.writeable = False
        return SimulatedGyro(
            time_s=time_s,
            rate_deg_s=output,
            fs_hz=fs,
            seed=seed,
            params=p,
            discretization="none" if p.natural_frequency_hz is None else self.discretization,
            components_deg_s=MappingProxyType({}),
            axes=tuple(AXES[c] for c in columns),
        )

    def _bias(self, n: int, accel, temperature_c) -> np.ndarray | None:
        p = self.params
        g_matrix = np.asarray(p.g_sensitivity_deg_s_per_m_s2)
        const = np.asarray(p.constant_bias_deg_s)
        temp_coeff = np.asarray(p.temp_bias_deg_s_per_c)
        use_g = accel is not None and np.any(g_matrix != 0)
        use_t = temperature_c is not None and np.any(temp_coeff != 0)
        if not (np.any(const != 0) or use_g or use_t):
            return None
        bias = np.broadcast_to(const, (n, 3)).copy()
        if use_g:
            bias += _rate_array(accel, "accel", n) @ g_matrix.T
        if use_t:
            temp = np.asarray(temperature_c, dtype=float)
            if temp.ndim == 0:
                temp = np.full(n, float(temp))
            if temp.shape != (n,) or not np.all(np.isfinite(temp)):
                raise ImucharError(
                    f"temperature_c must be a finite scalar or {n} values (one per sample), got shape {temp.shape}"
                )
            bias += np.outer(temp - p.reference_temperature_c, temp_coeff)
        return bias
