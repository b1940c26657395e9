"""A three-axis gyroscope simulator equivalent to Simulink's *Three-Axis Gyroscope*.

The reference is the Aerospace Blockset Three-Axis Gyroscope block [1]_
(measured rate = scale-factor/cross-coupling matrix × true rate + bias +
g-sensitive bias + white noise, through optional second-order dynamics and
saturation). The thesis (Young 2015, sec. 4.4) built a reduced version of it
with a 16-bit saturation. To make every region of the Allan deviation appear
this model also adds the IEEE Std 952 [2]_ bias-instability and rate-random-walk
terms, and rounds the output to the LSB.

The chain, for an ``n×3`` true rate ``ω`` in deg/s sampled at ``fs``::

    u      = ω · Mᵀ                       (M: 3×3 scale factor & cross coupling)
    y      = H(u),  H(s) = ωn² / (s² + 2ζωn s + ωn²)    (per axis; optional)
    analog = y + b + G·a + c_T·(T − T_ref) + w + f + r
    out    = saturate(quantize(analog, LSB), ±range)

with ``b`` the constant bias, ``G`` the g-sensitivity (deg/s per m/s²) applied
to the specific force ``a``, ``c_T`` a temperature coefficient, and three noise
terms, each from :mod:`imuchar_helpers.analysis.noise`:

* ``w``: white rate noise of density N = ARW/60 deg/√s (σ(τ) = N/√τ);
* ``f``: flicker noise with B = BI/3600 deg/s (Allan floor 0.6643·B); the
  generator removes the record mean, so this term never shifts the mean;
* ``r``: rate random walk with K = RRW/216000 deg/s/√s (σ(τ) = K·√(τ/3)).

Discretisation of H(s)
----------------------
The default is the zero-order hold (``scipy.signal.cont2discrete``,
``method="zoh"``): it is exact when the true rate is held constant over each
sample interval, which is how a sampled rate drives a continuous block, so the
step response equals the continuous one at every sample; its poles are
``exp(p·T)``, so it is stable and has unit DC gain at any rate, including the
thesis's 20 Hz where the Simulink-default ωn = 190 rad/s lies above Nyquist
(62.8 rad/s) and a prewarped bilinear map is undefined. Its price on sinusoids
is the hold's half-sample delay and ``sinc(f/fs)`` droop. ``"foh"`` (triangle
hold, exact for piecewise-linear input) has no delay and a ``sinc²(f/fs)``
droop, so it tracks sinusoids in phase; ``"bilinear"`` (Tustin, prewarped at
ωn) is offered for comparison. The tests check each of these statements.

Long records
------------
A stationary record longer than :data:`STREAM_ABOVE_SAMPLES` samples simulated
without its components (what the gyro-model chapter does at the run's own
length and rate) is made block by block (:data:`STREAM_BLOCK` rows) into a
memory-mapped scratch ``.npy`` (unlinked at once, so nothing is left behind:
its disk space goes with the last reference to the array), so the memory it
needs does not grow with the record. White noise and the rate random walk are
drawn from the same streams in the same order, so without flicker the record
is bit for bit the one the whole-array path gives; the flicker comes from
:class:`~imuchar_helpers.analysis.noise.FlickerStream` (Kasdin's filter,
approximated to about 1 % in Allan deviation, see there), its record mean
removed in a second pass over the file. Shorter records take the whole-array
path, unchanged.

Determinism
-----------
Every random term of every axis draws from its own stream,
``numpy.random.SeedSequence(seed, spawn_key=(term, axis))`` (the same streams
``SeedSequence(seed).spawn`` would give), so one seed reproduces a run exactly
and switching a term or an axis off leaves every other component unchanged.

References
----------
.. [1] MathWorks, Aerospace Blockset, "Three-axis Gyroscope" block reference
   (after R. M. Rogers, *Applied Mathematics in Integrated Navigation
   Systems*, AIAA, 2000).
.. [2] IEEE Std 952-1997, Annex C, eq. (C.2) and Table C.1.
.. [3] N. J. Kasdin and T. Walter, "Discrete simulation of power law noise",
   Proc. IEEE Frequency Control Symposium, 1992.
"""

from __future__ import annotations

import math
import os
import tempfile
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, fields, replace
from types import MappingProxyType

import numpy as np
import pandas as pd
from scipy import signal

from imuchar_helpers.analysis import noise
from imuchar_helpers.units import AXES, DEG_S_RT_S_TO_DEG_H_RT_H
from imuchar_helpers.errors import ImucharError, positive_number
from imuchar_helpers.metrics import RunMetrics

__all__ = [
    "ARW_PER_N",
    "BI_PER_B",
    "RRW_PER_K",
    "SIMULINK_NATURAL_FREQUENCY_HZ",
    "SIMULINK_DAMPING",
    "GyroParams",
    "GyroModel",
    "SimulatedGyro",
    "ResponseDemo",
    "quantize",
    "saturate",
    "discretize_dynamics",
    "dynamics_transfer_function",
    "response_demo",
]

ARW_PER_N = 60.0  # deg/√h per deg/√s
BI_PER_B = 3600.0  # deg/h per deg/s
RRW_PER_K = DEG_S_RT_S_TO_DEG_H_RT_H  # deg/h/√h per deg/s/√s
SIMULINK_NATURAL_FREQUENCY_HZ = 190.0 / (2.0 * math.pi)  # block default ωn = 190 rad/s
SIMULINK_DAMPING = 0.707  # block default ζ

_TERM_STREAM = {"white": 0, "flicker": 1, "rrw": 2}
_DISCRETIZATIONS = ("zoh", "foh", "bilinear")
_OFF_TERMS = ("white", "flicker", "rrw", "bias", "dynamics", "quantization", "saturation")

#: Rows per block of the quantizer and saturation pass (elementwise, so blocks change nothing).
_OUTPUT_BLOCK = 1 << 18
#: Stationary records longer than this (samples), without components, are simulated block by block into a scratch file.
STREAM_ABOVE_SAMPLES = 1 << 22
#: Rows per block of the streamed simulation (8 MiB per axis).
STREAM_BLOCK = 1 << 20


# --------------------------------------------------------------------------- helpers


def _vec3(value, name: str, *, nonnegative: bool = False) -> tuple[float, float, float]:
    arr = np.asarray(value, dtype=float)
    if arr.ndim == 0:
        arr = np.full(3, float(arr))
    if arr.shape != (3,):
        raise ImucharError(f"GyroParams.{name} must be a scalar or 3 values (x, y, z), got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ImucharError(f"GyroParams.{name} must be finite, got {arr.tolist()}; use 0 to switch a term off")
    if nonnegative and np.any(arr < 0):
        raise ImucharError(f"GyroParams.{name} must be zero or positive, got {arr.tolist()}; use 0 to switch a term off")
    return tuple(float(v) for v in arr)


def _mat3(value, name: str) -> tuple[tuple[float, ...], ...]:
    arr = np.asarray(value, dtype=float)
    if arr.ndim == 0:
        arr = float(arr) * np.eye(3)
    if arr.shape != (3, 3):
        raise ImucharError(f"GyroParams.{name} must be a scalar or a 3x3 matrix, got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ImucharError(f"GyroParams.{name} must be finite, got {arr.tolist()}")
    return tuple(tuple(float(v) for v in row) for row in arr)


def _positive(value, name: str) -> float:
    return positive_number(value, name)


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


def _rng(seed: int, term: str, axis: int) -> np.random.Generator:
    return np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(_TERM_STREAM[term], axis)))


def _check_seed(seed) -> int:
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ImucharError(f"seed must be a non-negative integer, got {seed!r}; pass e.g. seed=0")
    return int(seed)


def _columns(axes) -> list:
    chosen = [axes] if isinstance(axes, str) else list(axes)
    if not chosen or any(a not in AXES for a in chosen) or len(set(chosen)) != len(chosen):
        raise ImucharError(f"axes={axes!r}: give distinct axes among {', '.join(AXES)}, e.g. ('x',)")
    return [AXES.index(a) for a in chosen]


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


def _n_samples(duration_s: float, fs: float) -> int:
    duration_s = _positive(duration_s, "duration_s")
    n = int(round(duration_s * fs))
    if n < 2:
        raise ImucharError(f"duration_s={duration_s} at fs={fs} Hz gives {n} samples; simulate at least 2")
    return n


# --------------------------------------------------------------------------- quantization, saturation, dynamics


def quantize(rate_deg_s, resolution_deg_s: float) -> np.ndarray:
    """Round a rate to the nearest multiple of the LSB.

    Parameters
    ----------
    rate_deg_s : array_like
        Rate, deg/s.
    resolution_deg_s : float
        LSB, deg/s; 0 returns the input unchanged (no quantizer).

    Returns
    -------
    numpy.ndarray
        ``LSB · round(rate/LSB)``, deg/s; the error is at most LSB/2 and is
        unbiased for a smooth input (unlike truncation, which biases by −LSB/2).
    """
    rate = np.asarray(rate_deg_s, dtype=float)
    if resolution_deg_s < 0 or not math.isfinite(resolution_deg_s):
        raise ImucharError(f"resolution_deg_s must be zero or positive, got {resolution_deg_s!r}")
    if resolution_deg_s == 0:
        return rate.copy()
    return np.round(rate / resolution_deg_s) * resolution_deg_s


def saturate(rate_deg_s, range_deg_s: float | None, *, resolution_deg_s: float = 0.0) -> np.ndarray:
    """Clip a rate to the measurement range.

    Parameters
    ----------
    rate_deg_s : array_like
        Rate, deg/s.
    range_deg_s : float or None
        Range, ±deg/s; ``None`` means no saturation.
    resolution_deg_s : float, optional
        LSB, deg/s. With an LSB the limit is the largest multiple of it not
        beyond the range (the largest code), so a clipped sample stays on the
        LSB grid; for the default 16-bit LSB (2·range/2¹⁶) that is the range itself.

    Returns
    -------
    numpy.ndarray
        The clipped rate, deg/s, never beyond ±range.
    """
    rate = np.asarray(rate_deg_s, dtype=float)
    if range_deg_s is None:
        return rate.copy()
    limit = float(range_deg_s)
    if resolution_deg_s > 0:
        # the 1e-9 keeps an exact multiple (range/LSB = 32768) from flooring one code low
        limit = math.floor(limit / resolution_deg_s + 1e-9) * resolution_deg_s
        limit = min(limit, float(range_deg_s))
    return np.clip(rate, -limit, limit)


def dynamics_transfer_function(natural_frequency_hz: float, damping: float) -> signal.TransferFunction:
    """The continuous sensor dynamics H(s) = ωn²/(s² + 2ζωn s + ωn²), unit DC gain.

    Parameters
    ----------
    natural_frequency_hz : float
        Natural frequency fn, Hz (ωn = 2π·fn rad/s).
    damping : float
        Damping ratio ζ.

    Returns
    -------
    scipy.signal.TransferFunction
        Continuous-time H(s), s in rad/s.
    """
    wn = 2.0 * math.pi * _positive(natural_frequency_hz, "natural_frequency_hz")
    zeta = _positive(damping, "damping")
    return signal.TransferFunction([wn**2], [1.0, 2.0 * zeta * wn, wn**2])


def discretize_dynamics(natural_frequency_hz: float, damping: float, fs: float, *, method: str = "zoh"):
    """Discrete-time coefficients of the sensor dynamics H(s) at sampling rate ``fs``.

    Parameters
    ----------
    natural_frequency_hz : float
        Natural frequency, Hz.
    damping : float
        Damping ratio.
    fs : float
        Sampling rate, Hz.
    method : {"zoh", "foh", "bilinear"}
        ``"zoh"``: zero-order hold, exact for a rate held over each sample
        (default; see the module docstring). ``"foh"``: triangle hold, exact for
        a piecewise-linear rate. ``"bilinear"``: Tustin map prewarped so the
        response at ωn is exact; needs ωn below Nyquist.

    Returns
    -------
    (b, a) : tuple of numpy.ndarray
        Numerator and denominator in z⁻¹ for :func:`scipy.signal.lfilter`;
        dimensionless (deg/s in, deg/s out), with ``sum(b)/sum(a) = 1``.
    """
    fs = _positive(fs, "fs")
    tf = dynamics_transfer_function(natural_frequency_hz, damping)
    num, den = tf.num, tf.den
    if method in ("zoh", "foh"):
        b, a, _ = signal.cont2discrete((num, den), 1.0 / fs, method=method)
        b, a = np.ravel(b), np.ravel(a)
    elif method == "bilinear":
        wn = 2.0 * math.pi * natural_frequency_hz
        if wn >= math.pi * fs:
            raise ImucharError(
                f"bilinear discretisation needs the natural frequency ({natural_frequency_hz:.4g} Hz) below Nyquist "
                f"({fs / 2:.4g} Hz); use method='zoh' or sample faster"
            )
        # Tustin with the substitution constant chosen so H(e^{jωn T}) = H(jωn)
        b, a = signal.bilinear(num, den, fs=wn / (2.0 * math.tan(wn / (2.0 * fs))))
    else:
        raise ImucharError(f"unknown discretisation method {method!r}; use one of {', '.join(_DISCRETIZATIONS)}")
    # cont2discrete leaves round-off in a leading numerator zero and the DC gain; fix both exactly
    b = np.where(np.abs(b) < 1e-14 * np.max(np.abs(b)), 0.0, b)
    b = b * (np.sum(a) / np.sum(b))
    return b, a


# --------------------------------------------------------------------------- parameters


@dataclass(frozen=True)
class GyroParams:
    """Error parameters of a three-axis gyro. Per-axis terms are (x, y, z) tuples.

    Scalars given for a per-axis term apply to all three axes. A noise term of
    zero is switched off.

    Attributes
    ----------
    arw_deg_rt_hr : (3,) float
        Angle random walk, deg/√h (white rate noise of density N = ARW/60 deg/√s).
    bias_instability_deg_hr : (3,) float
        Bias instability B, deg/h (flicker noise, Allan floor 0.6643·B; IEEE 952).
    rrw_deg_hr_rt_hr : (3,) float
        Rate random walk K, deg/h/√h (K/216000 in deg/s/√s).
    constant_bias_deg_s : (3,) float
        Constant (turn-on) bias, deg/s.
    g_sensitivity_deg_s_per_m_s2 : (3, 3) float
        G in ``bias = G · a``, deg/s per m/s² of specific force ``a`` (the
        Simulink block uses rad/s per g; divide by 9.80665 and convert).
    scale_cross : (3, 3) float
        Scale-factor (diagonal) and cross-coupling (off-diagonal) matrix,
        dimensionless; ``u = M · ω``. Identity by default.
    natural_frequency_hz : float or None
        Natural frequency of the second-order dynamics, Hz; ``None`` for none.
    damping : float
        Damping ratio of the dynamics.
    range_deg_s : float or None
        Saturation, ±deg/s; ``None`` for none.
    resolution_deg_s : float or None
        LSB, deg/s. ``None`` (default) resolves to 16 bits over the range,
        2·range/2¹⁶, or to 0 (no quantizer) without a range. 0 switches it off.
        It is resolved at construction, so ``dataclasses.replace`` with a new
        range keeps the old LSB unless ``resolution_deg_s=None`` is passed too.
    temp_bias_deg_s_per_c : (3,) float
        Bias temperature coefficient, deg/s per °C, relative to ``reference_temperature_c``.
    reference_temperature_c : float
        Temperature at which the temperature bias is zero, °C.
    notes : tuple of str
        Provenance and the reason each switched-off term is off.
    """

    arw_deg_rt_hr: tuple = (0.0, 0.0, 0.0)
    bias_instability_deg_hr: tuple = (0.0, 0.0, 0.0)
    rrw_deg_hr_rt_hr: tuple = (0.0, 0.0, 0.0)
    constant_bias_deg_s: tuple = (0.0, 0.0, 0.0)
    g_sensitivity_deg_s_per_m_s2: tuple = ((0.0,) * 3,) * 3
    scale_cross: tuple = ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0))
    natural_frequency_hz: float | None = None
    damping: float = SIMULINK_DAMPING
    range_deg_s: float | None = None
    resolution_deg_s: float | None = None
    temp_bias_deg_s_per_c: tuple = (0.0, 0.0, 0.0)
    reference_temperature_c: float = 25.0
    notes: tuple = ()

    def __post_init__(self):
        set_ = object.__setattr__
        for name in ("arw_deg_rt_hr", "bias_instability_deg_hr", "rrw_deg_hr_rt_hr"):
            set_(self, name, _vec3(getattr(self, name), name, nonnegative=True))
        for name in ("constant_bias_deg_s", "temp_bias_deg_s_per_c"):
            set_(self, name, _vec3(getattr(self, name), name))
        for name in ("g_sensitivity_deg_s_per_m_s2", "scale_cross"):
            set_(self, name, _mat3(getattr(self, name), name))
        if self.natural_frequency_hz is not None:
            set_(self, "natural_frequency_hz", _positive(self.natural_frequency_hz, "GyroParams.natural_frequency_hz"))
        set_(self, "damping", _positive(self.damping, "GyroParams.damping"))
        if self.range_deg_s is not None:
            set_(self, "range_deg_s", _positive(self.range_deg_s, "GyroParams.range_deg_s"))
        if self.resolution_deg_s is None:
            lsb = 2.0 * self.range_deg_s / 2**16 if self.range_deg_s is not None else 0.0
        else:
            lsb = float(self.resolution_deg_s)
            if not math.isfinite(lsb) or lsb < 0:
                raise ImucharError(f"GyroParams.resolution_deg_s must be zero or positive, got {self.resolution_deg_s!r}")
        set_(self, "resolution_deg_s", lsb)
        ref = float(self.reference_temperature_c)
        if not math.isfinite(ref):
            raise ImucharError(f"GyroParams.reference_temperature_c must be finite, got {ref!r}")
        set_(self, "reference_temperature_c", ref)
        set_(self, "notes", tuple(str(n) for n in self.notes))

    # unit conversions used by the simulator (IEEE 952 coefficients)
    @property
    def noise_density_deg_rt_s(self) -> np.ndarray:
        """N per axis, deg/√s (= ARW/60)."""
        return np.asarray(self.arw_deg_rt_hr) / ARW_PER_N

    @property
    def bias_instability_deg_s(self) -> np.ndarray:
        """B per axis, deg/s (= BI/3600)."""
        return np.asarray(self.bias_instability_deg_hr) / BI_PER_B

    @property
    def rrw_deg_s_rt_s(self) -> np.ndarray:
        """K per axis, deg/s/√s (= RRW/216000)."""
        return np.asarray(self.rrw_deg_hr_rt_hr) / RRW_PER_K

    def switched_off(self, *terms: str) -> GyroParams:
        """A copy with the named terms off.

        Parameters
        ----------
        *terms : str
            Any of ``"white"``, ``"flicker"``, ``"rrw"``, ``"bias"`` (constant,
            g-sensitive and temperature bias), ``"dynamics"``, ``"quantization"``,
            ``"saturation"``.
        """
        changes: dict = {}
        for term in terms:
            if term == "white":
                changes["arw_deg_rt_hr"] = 0.0
            elif term == "flicker":
                changes["bias_instability_deg_hr"] = 0.0
            elif term == "rrw":
                changes["rrw_deg_hr_rt_hr"] = 0.0
            elif term == "bias":
                changes.update(constant_bias_deg_s=0.0, g_sensitivity_deg_s_per_m_s2=0.0, temp_bias_deg_s_per_c=0.0)
            elif term == "dynamics":
                changes["natural_frequency_hz"] = None
            elif term == "quantization":
                changes["resolution_deg_s"] = 0.0
            elif term == "saturation":
                changes["range_deg_s"] = None
                changes.setdefault("resolution_deg_s", self.resolution_deg_s)  # keep the LSB it had
            else:
                raise ImucharError(f"unknown term {term!r} in switched_off(); use any of {', '.join(_OFF_TERMS)}")
        return replace(self, **changes)

    @classmethod
    def from_datasheet(cls, datasheet) -> GyroParams:
        """Parameters from a :class:`~imuchar_helpers.io.datasheets.Datasheet`.

        The datasheet's scalar ARW, bias instability and RRW apply to all three
        axes (the thesis quotes the x axis only). Absent optional values switch
        their term off: no RRW, no dynamics. Constant bias, g-sensitivity and
        cross coupling are not datasheet values here and stay zero / identity.
        """
        rrw = datasheet.gyro_rrw_deg_hr_rt_hr
        notes = [f"from datasheet '{datasheet.name}' ({datasheet.path or 'in memory'}): scalar values applied to x, y and z"]
        if rrw is None:
            notes.append("rrw off: the datasheet gives no rate random walk")
        if datasheet.gyro_natural_frequency_hz is None:
            notes.append("dynamics off: the datasheet gives no natural frequency")
        notes.extend(f"assumption {key}: {reason}" for key, reason in datasheet.assumptions)
        return cls(
            arw_deg_rt_hr=datasheet.gyro_arw_deg_rt_hr,
            bias_instability_deg_hr=datasheet.gyro_bias_instability_deg_hr,
            rrw_deg_hr_rt_hr=0.0 if rrw is None else rrw,
            natural_frequency_hz=datasheet.gyro_natural_frequency_hz,
            damping=SIMULINK_DAMPING if datasheet.gyro_damping is None else datasheet.gyro_damping,
            range_deg_s=datasheet.gyro_range_deg_s,
            resolution_deg_s=datasheet.gyro_resolution_deg_s,
            notes=tuple(notes),
        )

    @classmethod
    def from_metrics(cls, metrics: RunMetrics | Mapping, device: str, *, base: GyroParams | None = None) -> GyroParams:
        """Parameters measured by the project, read from a run's metrics.

        Reads ``devices.<device>.gyro.<axis>`` for axis x, y, z (see
        :mod:`imuchar_helpers.metrics`): the bias (becomes the constant bias)
        and the terms ``arw_deg_rt_hr``, ``bias_instability_deg_hr``,
        ``rrw_deg_hr_rt_hr``. An unresolved term (value None) switches that term
        off on that axis; its ``reason`` is kept in :attr:`notes`.

        Parameters
        ----------
        metrics : RunMetrics or mapping
            The run's metrics (:func:`imuchar_helpers.metrics.read_metrics`), or
            a dict in that format (validated against the schema).
        device : str
            Device id, e.g. ``"epson"``.
        base : GyroParams, optional
            Supplies what measurements do not: scale/cross coupling,
            g-sensitivity, dynamics, range, resolution, temperature terms
            (e.g. ``GyroParams.from_datasheet(...)``). Default: none of them.
        """
        where = f"metrics['devices'][{device!r}]['gyro']"
        run = metrics if isinstance(metrics, RunMetrics) else RunMetrics.excerpt(metrics)
        gyro = run.sensor(device, "gyro")
        terms = ("arw_deg_rt_hr", "bias_instability_deg_hr", "rrw_deg_hr_rt_hr")
        values: dict[str, list[float]] = {name: [] for name in ("bias_deg_s", *terms)}
        notes = [f"measured values from {where}"]
        for axis in AXES:
            entry = gyro.get(axis)
            if entry is None:
                raise ImucharError(f"{where} has no axis '{axis}'; every axis x, y, z is needed")
            if entry.bias is None:
                raise ImucharError(f"{where}['{axis}'] has no bias_deg_s; run the static chapter (01) first")
            values["bias_deg_s"].append(float(entry.bias))
            for term in terms:
                metric = entry.term(term)
                if metric is None:
                    raise ImucharError(f"{where}['{axis}'] has no '{term}'; it must be an object with a 'value' (float or null)")
                values[term].append(0.0 if metric.value is None else float(metric.value))
                if metric.value is None:
                    notes.append(f"{axis} {term} off: {metric.reason or 'no value measured (no reason given)'}")
        base = base or cls()
        return replace(
            base,
            constant_bias_deg_s=tuple(values["bias_deg_s"]),
            arw_deg_rt_hr=tuple(values["arw_deg_rt_hr"]),
            bias_instability_deg_hr=tuple(values["bias_instability_deg_hr"]),
            rrw_deg_hr_rt_hr=tuple(values["rrw_deg_hr_rt_hr"]),
            notes=base.notes + tuple(notes),
        )

    def to_dict(self) -> dict:
        """Plain JSON-able dict (lists of floats, ``None`` where a term is absent)."""
        out = {}
        for f in fields(self):
            value = getattr(self, f.name)
            if isinstance(value, tuple):
                value = [list(v) if isinstance(v, tuple) else v for v in value]
            out[f.name] = value
        return out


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
        ``"white"``, ``"flicker"``, ``"rrw"`` (each present only when on) and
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
    """The simulator. See the module docstring for the chain and its choices.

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

        output = analog if not keep_components else np.empty_like(analog)
        for start in range(0, n, _OUTPUT_BLOCK):
            block = slice(start, start + _OUTPUT_BLOCK)
            output[block] = saturate(quantize(analog[block], p.resolution_deg_s), p.range_deg_s, resolution_deg_s=p.resolution_deg_s)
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
            memory-mapped scratch file (see the module docstring, "Long records"); tests pass a small value.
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
        walk_first = {}
        flicker_sums = np.zeros(len(columns))
        output = _scratch_array((n, len(columns)), scratch_dir)
        time_s = _scratch_array((n,), scratch_dir)

        def finish(values):
            return saturate(quantize(values, p.resolution_deg_s), p.range_deg_s, resolution_deg_s=p.resolution_deg_s)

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
                    analog[:, i] += density[c] * np.sqrt(fs) * white_rng[c].standard_normal(m)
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
            output[rows] = analog if flicker_streams else finish(analog)
        if flicker_streams:  # the flicker generator's record mean is removed, as flicker_noise does
            mean = flicker_sums / n
            for start in range(0, n, block_rows):
                rows = slice(start, start + block_rows)
                output[rows] = finish(output[rows] - mean)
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


# --------------------------------------------------------------------------- responses for the report


@dataclass(frozen=True, eq=False)
class ResponseDemo:
    """Noise-free responses of the x axis that show the dynamics, the LSB and the range.

    All rates in deg/s, times in s. ``*_continuous_*`` are the continuous-time
    responses ``scale_x · H(s)`` on a fine grid; ``sine_gain`` and
    ``sine_phase_deg`` are |H(jω)| and arg H(jω) at ``sine_hz`` (without the
    scale factor). ``scale_x`` is the x-to-x entry of the scale/cross-coupling matrix.
    """

    fs_hz: float
    scale_x: float
    discretization: str
    natural_frequency_hz: float | None
    damping: float
    resolution_deg_s: float
    range_deg_s: float | None
    step_time_s: np.ndarray
    step_input_deg_s: np.ndarray
    step_output_deg_s: np.ndarray
    step_continuous_time_s: np.ndarray
    step_continuous_deg_s: np.ndarray
    ramp_time_s: np.ndarray
    ramp_input_deg_s: np.ndarray
    ramp_output_deg_s: np.ndarray
    sine_hz: float
    sine_time_s: np.ndarray
    sine_input_deg_s: np.ndarray
    sine_output_deg_s: np.ndarray
    sine_continuous_time_s: np.ndarray
    sine_continuous_deg_s: np.ndarray
    sine_gain: float
    sine_phase_deg: float
    clip_hz: float
    clip_time_s: np.ndarray
    clip_input_deg_s: np.ndarray
    clip_output_deg_s: np.ndarray


def response_demo(
    params: GyroParams, fs: float, *, step_deg_s: float = 1.0, sine_hz: float | None = None, discretization: str = "zoh"
) -> ResponseDemo:
    """Compute the step, ramp and sine responses used by :func:`plotting.model.plot_step_and_sine`.

    The noise and bias terms are switched off so only the deterministic chain
    shows: a step of ``step_deg_s`` (dynamics), a slow ramp over eight output
    LSBs (quantization staircase), a sine at ``sine_hz`` of half the range
    (gain and phase of H), and a slow sine of 1.5× the range (saturation). The
    last three inputs are divided by the x scale factor, so they reach the LSB
    and the range whatever the scale factor is.

    Parameters
    ----------
    params : GyroParams
        Sensor parameters (noise terms are ignored).
    fs : float
        Sampling rate, Hz. Pick it well above the natural frequency to see the
        dynamics; at the thesis's 20 Hz a 30 Hz resonance is not resolved.
    step_deg_s : float
        Step height, deg/s.
    sine_hz : float, optional
        Sine frequency, Hz; default the natural frequency (where |H| = 1/(2ζ)
        and the phase is −90°), or fs/20 without dynamics.
    discretization : str
        Passed to :class:`GyroModel`.
    """
    fs = _positive(fs, "fs")
    quiet = params.switched_off("white", "flicker", "rrw", "bias")
    model = GyroModel(quiet, discretization=discretization, initial_state="rest")
    fn = quiet.natural_frequency_hz
    lsb = quiet.resolution_deg_s
    scale_x = quiet.scale_cross[0][0]
    # inputs are sized by the output they produce, so a scale factor (the thesis's 0.125) still reaches the range
    drive = 1.0 / scale_x if scale_x != 0 else 1.0
    full_range = quiet.range_deg_s if quiet.range_deg_s is not None else 10.0 * abs(step_deg_s)
    sine_hz = _positive(sine_hz if sine_hz is not None else (fn if fn is not None else fs / 20.0), "sine_hz")
    if sine_hz >= fs / 2:
        raise ImucharError(f"sine_hz={sine_hz} is not below Nyquist ({fs / 2} Hz); pick a lower frequency or sample faster")

    def run(x_rate):
        rate = np.zeros((x_rate.size, 3))
        rate[:, 0] = x_rate
        return model.simulate(rate, fs, seed=0, keep_components=False).rate_deg_s[:, 0]

    # step: settle time ~ 8/(ζωn), at least 20 samples before and after
    settle_s = 8.0 / (quiet.damping * 2 * math.pi * fn) if fn is not None else 20.0 / fs
    n_pre = max(5, int(round(0.1 * settle_s * fs)))
    n_step = max(40, int(round(settle_s * fs)))
    step_in = np.r_[np.zeros(n_pre), np.full(n_step, float(step_deg_s))]
    step_t = np.arange(step_in.size) / fs
    t_fine = np.linspace(0.0, step_t[-1], 20 * step_in.size)
    if fn is not None:
        _, y_fine = signal.step(dynamics_transfer_function(fn, quiet.damping), T=t_fine)
    else:
        y_fine = np.ones_like(t_fine)
    t0 = n_pre / fs  # the held step starts at this sample
    cont = np.where(t_fine >= t0, scale_x * step_deg_s * np.interp(t_fine - t0, t_fine, y_fine), 0.0)

    # ramp across eight LSBs, slow enough that the dynamics add no visible lag
    ramp_lsb = lsb if lsb > 0 else abs(step_deg_s) / 100.0
    n_ramp = max(200, int(round(20 * settle_s * fs)))
    ramp_in = np.linspace(0.0, 8.0 * ramp_lsb * drive, n_ramp)

    # sine at sine_hz: 5 periods; the continuous reference is lsim of the unheld sine on a 20x grid
    n_sine = int(round(5 * fs / sine_hz))
    sine_t = np.arange(n_sine) / fs
    amplitude = 0.5 * full_range * drive
    sine_in = amplitude * np.sin(2 * math.pi * sine_hz * sine_t)
    sine_tc = np.linspace(0.0, sine_t[-1], 20 * n_sine)
    if fn is not None:
        tf = dynamics_transfer_function(fn, quiet.damping)
        _, sine_cont, _ = signal.lsim(tf, scale_x * amplitude * np.sin(2 * math.pi * sine_hz * sine_tc), sine_tc)
        response = signal.freqs(tf.num, tf.den, worN=[2 * math.pi * sine_hz])[1][0]
    else:
        sine_cont = scale_x * amplitude * np.sin(2 * math.pi * sine_hz * sine_tc)
        response = 1.0 + 0.0j

    clip_hz = sine_hz / 10.0
    n_clip = int(round(2 * fs / clip_hz))
    clip_t = np.arange(n_clip) / fs
    clip_in = 1.5 * full_range * drive * np.sin(2 * math.pi * clip_hz * clip_t)

    return ResponseDemo(
        fs_hz=fs,
        scale_x=scale_x,
        discretization=discretization if fn is not None else "none",
        natural_frequency_hz=fn,
        damping=quiet.damping,
        resolution_deg_s=lsb,
        range_deg_s=quiet.range_deg_s,
        step_time_s=step_t,
        step_input_deg_s=step_in,
        step_output_deg_s=run(step_in),
        step_continuous_time_s=t_fine,
        step_continuous_deg_s=cont,
        ramp_time_s=np.arange(n_ramp) / fs,
        ramp_input_deg_s=ramp_in,
        ramp_output_deg_s=run(ramp_in),
        sine_hz=sine_hz,
        sine_time_s=sine_t,
        sine_input_deg_s=sine_in,
        sine_output_deg_s=run(sine_in),
        sine_continuous_time_s=sine_tc,
        sine_continuous_deg_s=np.asarray(sine_cont, dtype=float),
        sine_gain=float(abs(response)),
        sine_phase_deg=float(np.degrees(np.angle(response))),
        clip_hz=clip_hz,
        clip_time_s=clip_t,
        clip_input_deg_s=clip_in,
        clip_output_deg_s=run(clip_in),
    )
