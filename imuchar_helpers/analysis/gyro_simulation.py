"""The gyro simulator: :class:`GyroModel` and the record it makes, :class:`SimulatedGyro`.

The chain, the discretisation, the streamed path for long records and the
seeding are described in :mod:`imuchar_helpers.analysis.gyro_model`, which
re-exports every public name here.
"""

from __future__ import annotations

import os
import tempfile
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, replace
from types import MappingProxyType

import numpy as np
import pandas as pd
from scipy import signal

from imuchar_helpers.analysis import noise
from imuchar_helpers.analysis.gyro_effects import DISCRETIZATIONS, discretize_dynamics, quantize, saturate
from imuchar_helpers.analysis.gyro_params import GyroParams
from imuchar_helpers.analysis.gyro_terms import PublishedTerms, StaticStreams, term_rng
from imuchar_helpers.errors import ImucharError, positive_number
from imuchar_helpers.units import AXES

__all__ = ["STREAM_ABOVE_SAMPLES", "STREAM_BLOCK", "GyroModel", "SimulatedGyro", "sample_count"]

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


def _check_seed(seed) -> int:
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ImucharError(f"seed must be a non-negative integer, got {seed!r}; pass e.g. seed=0")
    return int(seed)


def _columns(axes) -> list:
    chosen = [axes] if isinstance(axes, str) else list(axes)
    if not chosen or any(a not in AXES for a in chosen) or len(set(chosen)) != len(chosen):
        raise ImucharError(f"axes={axes!r}: give distinct axes among {', '.join(AXES)}, e.g. ('x',)")
    return [AXES.index(a) for a in chosen]


def sample_count(duration_s: float, fs: float) -> int:
    """The number of samples of ``duration_s`` seconds at ``fs`` Hz, ``round(duration_s·fs)``, at least 2."""
    duration_s = positive_number(duration_s, "duration_s")
    n = int(round(duration_s * fs))
    if n < 2:
        raise ImucharError(f"duration_s={duration_s} at fs={fs} Hz gives {n} samples; simulate at least 2")
    return n


def _output_stage(params, analog: np.ndarray) -> np.ndarray:
    """The digital output of an analog rate block: quantized to the LSB, then clipped to the range."""
    return saturate(quantize(analog, params.resolution_deg_s), params.range_deg_s,
                    resolution_deg_s=params.resolution_deg_s)


def _scratch_array(shape, scratch_dir) -> np.ndarray:
    """A float64 array of ``shape`` memory-mapped on a scratch ``.npy`` file, unlinked at once (Linux keeps the
    mapping).
    """
    handle, path = tempfile.mkstemp(prefix="imuchar-sim-", suffix=".npy", dir=scratch_dir)
    os.close(handle)
    try:
        return np.lib.format.open_memmap(path, mode="w+", dtype=np.float64, shape=shape)
    finally:
        try:
            os.unlink(path)
        except OSError:  # pragma: no cover - a platform that keeps open files: left to the temp folder's cleaning
            pass


def _add_noise_terms(params: GyroParams, analog: np.ndarray, components: dict, n: int, fs: float, seed: int,
                     keep_components: bool) -> None:
    """Add white noise, flicker and rate random walk into ``analog`` (n×3), each axis from its own stream.

    With ``keep_components`` each term is also kept in ``components`` (one n×3 array per term).
    """
    for term, coefficient, generator in (
        ("white", params.noise_density_deg_rt_s, noise.white_noise),
        ("flicker", params.bias_instability_deg_s, noise.flicker_noise),
        ("rrw", params.rrw_deg_s_rt_s, noise.random_walk_noise),
    ):
        if not np.any(coefficient > 0):
            continue
        part = np.zeros((n, 3)) if keep_components else None
        for axis in range(3):
            if coefficient[axis] > 0:
                samples = generator(n, fs, float(coefficient[axis]), rng=term_rng(seed, term, axis))
                if part is None:
                    analog[:, axis] += samples
                else:
                    part[:, axis] = samples
                del samples
        if part is not None:
            components[term] = part
            analog += part


def _add_published_terms(params: GyroParams, analog: np.ndarray, components: dict, n: int, fs: float, seed: int,
                         keep_components: bool) -> None:
    """Add the published model's quantization, Gauss-Markov and ramp terms into ``analog`` (n×3)."""
    published = [PublishedTerms(params, axis, n, fs, seed) for axis in range(3)]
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
        if self.discretization not in DISCRETIZATIONS:
            raise ImucharError(f"unknown discretization {self.discretization!r}; use one of "
                               f"{', '.join(DISCRETIZATIONS)}")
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
        fs = positive_number(fs, "fs")
        seed = _check_seed(seed)
        rate = _rate_array(true_rate, "true_rate")
        n = rate.shape[0]
        if n < 2:
            raise ImucharError(f"true_rate has {n} rows; simulate at least 2 samples")
        p = self.params
        components: dict[str, np.ndarray] = {}
        rate_path, coeffs = self._rate_path(rate, fs)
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
        _add_noise_terms(p, analog, components, n, fs, seed, keep_components)
        _add_published_terms(p, analog, components, n, fs, seed, keep_components)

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

    def _rate_path(self, rate: np.ndarray, fs: float):
        """The true rate through scale factor / cross coupling and the dynamics, and the filter's ``(b, a)`` or None."""
        p = self.params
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
        return rate_path, coeffs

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
            memory-mapped scratch file (see :mod:`~imuchar_helpers.analysis.gyro_model`, "Long records"); tests pass a
            small value.
        block_rows : int
            Rows per block of the streamed path (the record does not depend on it).
        scratch_dir : str or os.PathLike, optional
            Folder of the streamed path's scratch files (default: the system's temp folder).
        """
        fs = positive_number(fs, "fs")
        n = sample_count(duration_s, fs)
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
                       components_deg_s=MappingProxyType({k: _frozen(v[:, columns]) for k,
                                                          v in sim.components_deg_s.items()}))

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
            raise ImucharError(f"temperature_c must be a finite scalar or {n} values (one per sample), got shape "
                               f"{temp.shape}")
        streams = StaticStreams(p, n, fs, seed, columns)
        output = _scratch_array((n, len(columns)), scratch_dir)
        time_s = _scratch_array((n,), scratch_dir)

        for start in range(0, n, block_rows):
            m = min(block_rows, n - start)
            rows = slice(start, start + m)
            time_s[rows] = np.arange(start, start + m) / fs
            analog = np.zeros((m, len(columns)))
            bias = self._bias(m, None if accel is None else accel[rows],
                              None if temp is None else (temp if not temp.ndim else temp[rows]))
            if bias is not None:
                analog += bias[:, columns]
            del bias
            streams.add(analog, start, m)
            output[rows] = analog if streams.flicker_streams else _output_stage(p, analog)
        if streams.flicker_streams:  # the flicker generator's record mean is removed, as flicker_noise does
            mean = streams.flicker_sums / n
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
