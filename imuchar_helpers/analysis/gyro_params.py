"""Error parameters of the three-axis gyro model (:class:`GyroParams`) and the IEEE 952 unit factors.

Part of the simulator in :mod:`imuchar_helpers.analysis.gyro_model`, which
re-exports every public name here.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields, replace

import numpy as np

from imuchar_helpers.errors import ImucharError, positive_number
from imuchar_helpers.units import DEG_S_RT_S_TO_DEG_H_RT_H

__all__ = ["ARW_PER_N", "BI_PER_B", "RRW_PER_K", "SIMULINK_NATURAL_FREQUENCY_HZ", "SIMULINK_DAMPING", "GyroParams"]

ARW_PER_N = 60.0  # deg/√h per deg/√s
BI_PER_B = 3600.0  # deg/h per deg/s
RRW_PER_K = DEG_S_RT_S_TO_DEG_H_RT_H  # deg/h/√h per deg/s/√s
SIMULINK_NATURAL_FREQUENCY_HZ = 190.0 / (2.0 * math.pi)  # block default ωn = 190 rad/s
SIMULINK_DAMPING = 0.707  # block default ζ

_OFF_TERMS = ("white", "flicker", "rrw", "angle_quantization", "gauss_markov", "ramp", "bias", "dynamics",
              "quantization", "saturation")


def _vec3(value, name: str, *, nonnegative: bool = False) -> tuple[float, float, float]:
    arr = np.asarray(value, dtype=float)
    if arr.ndim == 0:
        arr = np.full(3, float(arr))
    if arr.shape != (3,):
        raise ImucharError(f"GyroParams.{name} must be a scalar or 3 values (x, y, z), got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ImucharError(f"GyroParams.{name} must be finite, got {arr.tolist()}; use 0 to switch a term off")
    if nonnegative and np.any(arr < 0):
        raise ImucharError(f"GyroParams.{name} must be zero or positive, got {arr.tolist()}; "
                           "use 0 to switch a term off")
    return tuple(float(v) for v in arr)


def _gauss_markov(value) -> tuple:
    """Per-axis Gauss-Markov processes: three tuples of (σ deg/s, τc s) pairs (one tuple for all axes is repeated)."""
    if value is None or (isinstance(value, (tuple, list)) and len(value) == 0):
        return ((), (), ())
    axes = list(value)
    if len(axes) != 3:
        raise ImucharError("GyroParams.gauss_markov must hold one tuple of (sigma_deg_s, tau_c_s) pairs per axis x, "
                           f"y, z, got {len(axes)} entries")
    out = []
    for axis, pairs in zip("xyz", axes):
        row = []
        for pair in pairs:
            try:
                sigma, tau_c = (float(v) for v in pair)
            except (TypeError, ValueError):
                raise ImucharError(f"GyroParams.gauss_markov {axis}: each process is a (sigma_deg_s, tau_c_s) pair, "
                                   f"got {pair!r}") from None
            if not (math.isfinite(sigma) and sigma >= 0 and math.isfinite(tau_c) and tau_c > 0):
                raise ImucharError(f"GyroParams.gauss_markov {axis}: sigma must be ≥ 0 and tau_c > 0 (both finite), "
                                   f"got ({sigma!r}, {tau_c!r})")
            row.append((sigma, tau_c))
        out.append(tuple(row))
    return tuple(out)


def _mat3(value, name: str) -> tuple[tuple[float, ...], ...]:
    arr = np.asarray(value, dtype=float)
    if arr.ndim == 0:
        arr = float(arr) * np.eye(3)
    if arr.shape != (3, 3):
        raise ImucharError(f"GyroParams.{name} must be a scalar or a 3x3 matrix, got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ImucharError(f"GyroParams.{name} must be finite, got {arr.tolist()}")
    return tuple(tuple(float(v) for v in row) for row in arr)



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
    quantization_deg : (3,) float
        IEEE 952 angle quantization Q, deg: white angle noise of that standard deviation per sample, so the
        rate is its difference times fs and σ²(τ) = 3Q²/τ² (not the output LSB, ``resolution_deg_s``).
    rate_ramp_deg_hr2 : (3,) float
        Rate ramp R, deg/h² (σ(τ) = R·τ/√2), drawn as R·(t − T/2) so the record mean is unchanged.
    gauss_markov : three tuples of (σ deg/s, τc s)
        First-order Gauss-Markov processes per axis (any number), as the Allan chapter selects them
        (``noise_model.gauss_markov``).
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
    quantization_deg: tuple = (0.0, 0.0, 0.0)
    rate_ramp_deg_hr2: tuple = (0.0, 0.0, 0.0)
    gauss_markov: tuple = ((), (), ())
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
        for name in ("arw_deg_rt_hr", "bias_instability_deg_hr", "rrw_deg_hr_rt_hr", "quantization_deg"):
            set_(self, name, _vec3(getattr(self, name), name, nonnegative=True))
        set_(self, "rate_ramp_deg_hr2", _vec3(self.rate_ramp_deg_hr2, "rate_ramp_deg_hr2"))
        set_(self, "gauss_markov", _gauss_markov(self.gauss_markov))
        for name in ("constant_bias_deg_s", "temp_bias_deg_s_per_c"):
            set_(self, name, _vec3(getattr(self, name), name))
        for name in ("g_sensitivity_deg_s_per_m_s2", "scale_cross"):
            set_(self, name, _mat3(getattr(self, name), name))
        if self.natural_frequency_hz is not None:
            fn = positive_number(self.natural_frequency_hz, "GyroParams.natural_frequency_hz")
            set_(self, "natural_frequency_hz", fn)
        set_(self, "damping", positive_number(self.damping, "GyroParams.damping"))
        if self.range_deg_s is not None:
            set_(self, "range_deg_s", positive_number(self.range_deg_s, "GyroParams.range_deg_s"))
        if self.resolution_deg_s is None:
            lsb = 2.0 * self.range_deg_s / 2**16 if self.range_deg_s is not None else 0.0
        else:
            lsb = float(self.resolution_deg_s)
            if not math.isfinite(lsb) or lsb < 0:
                raise ImucharError("GyroParams.resolution_deg_s must be zero or positive, got "
                                   f"{self.resolution_deg_s!r}")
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

    @property
    def rate_ramp_deg_s2(self) -> np.ndarray:
        """R per axis, deg/s² (= R[deg/h²]/3600²)."""
        return np.asarray(self.rate_ramp_deg_hr2) / BI_PER_B**2

    def allan_variance(self, tau_s, fs: float, axis: int = 0) -> np.ndarray:
        """The model's Allan variance of axis ``axis`` at ``tau_s`` (deg/s)², term by term (IEEE 952 Annex C).

        3Q²/τ² + N²/τ + (2 ln 2/π)·B² + K²τ/3 + R²τ²/2 + the Gauss-Markov processes' exact variance
        (:func:`imuchar_helpers.analysis.noise_model.gauss_markov_avar`), plus the output quantizer's white
        noise LSB²/12 per sample (density LSB/√(12·fs)) where a resolution is set. The dynamics, bias and
        saturation are left out (a static record's noise does not see them).
        """
        from imuchar_helpers.analysis.noise_model import gauss_markov_avar

        tau = np.asarray(tau_s, dtype=float)
        q = float(self.quantization_deg[axis])
        n = float(self.noise_density_deg_rt_s[axis])
        b = float(self.bias_instability_deg_s[axis])
        k = float(self.rrw_deg_s_rt_s[axis])
        r = float(self.rate_ramp_deg_s2[axis])
        white = n**2 + self.resolution_deg_s**2 / (12.0 * float(fs))
        avar = (3.0 * q**2 / tau**2 + white / tau + (2.0 * math.log(2.0) / math.pi) * b**2 + k**2 * tau / 3.0
                + r**2 * tau**2 / 2.0)
        for sigma, tau_c in self.gauss_markov[axis]:
            avar = avar + gauss_markov_avar(tau, sigma, tau_c)
        return avar

    def switched_off(self, *terms: str) -> GyroParams:
        """A copy with the named terms off.

        Parameters
        ----------
        *terms : str
            Any of ``"white"``, ``"flicker"``, ``"rrw"``, ``"angle_quantization"`` (Q),
            ``"gauss_markov"``, ``"ramp"`` (R), ``"bias"`` (constant,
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
            elif term == "angle_quantization":
                changes["quantization_deg"] = 0.0
            elif term == "gauss_markov":
                changes["gauss_markov"] = ((), (), ())
            elif term == "ramp":
                changes["rate_ramp_deg_hr2"] = 0.0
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
        axes (a datasheet often quotes one axis only). Absent optional values switch
        their term off: no RRW, no dynamics. Constant bias, g-sensitivity and
        cross coupling are not datasheet values here and stay zero / identity.
        """
        rrw = datasheet.gyro_rrw_deg_hr_rt_hr
        notes = [f"from datasheet '{datasheet.name}' ({datasheet.path or 'in memory'}): scalar values applied to x, y "
                 "and z"]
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
    def measured(cls, *, constant_bias_deg_s, arw_deg_rt_hr, bias_instability_deg_hr, rrw_deg_hr_rt_hr,
                 quantization_deg=0.0, rate_ramp_deg_hr2=0.0, gauss_markov=((), (), ()), notes=(),
                 base: GyroParams | None = None) -> GyroParams:
        """Parameters measured on a run, from plain values: every noise term and the constant bias, per axis.

        A term of zero is off on that axis (say why in ``notes``). The values are plain numbers: where they
        were read from (a run's report) is the caller's business.

        Parameters
        ----------
        constant_bias_deg_s, arw_deg_rt_hr, bias_instability_deg_hr, rrw_deg_hr_rt_hr : scalar or (3,) float
            The run's mean (deg/s) and the measured ARW, bias instability and RRW (see the attributes).
        quantization_deg, rate_ramp_deg_hr2 : scalar or (3,) float
            Q and R of the selected model, where it has them.
        gauss_markov : three tuples of (σ deg/s, τc s)
            The selected model's Gauss-Markov processes per axis.
        notes : sequence of str
            Appended to ``base``'s notes: where the values come from, which terms are off and why.
        base : GyroParams, optional
            Supplies what measurements do not: scale/cross coupling,
            g-sensitivity, dynamics, range, resolution, temperature terms
            (e.g. ``GyroParams.from_datasheet(...)``). Default: none of them.
        """
        base = base or cls()
        return replace(base, constant_bias_deg_s=constant_bias_deg_s, arw_deg_rt_hr=arw_deg_rt_hr,
                       bias_instability_deg_hr=bias_instability_deg_hr, rrw_deg_hr_rt_hr=rrw_deg_hr_rt_hr,
                       quantization_deg=quantization_deg, rate_ramp_deg_hr2=rate_ramp_deg_hr2,
                       gauss_markov=gauss_markov, notes=base.notes + tuple(notes))

    def to_dict(self) -> dict:
        """Plain JSON-able dict (lists of floats, ``None`` where a term is absent)."""
        def plain(value):
            return [plain(v) for v in value] if isinstance(value, tuple) else value

        return {f.name: plain(getattr(self, f.name)) for f in fields(self)}
