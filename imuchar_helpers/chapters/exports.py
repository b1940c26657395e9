"""Noise parameters in the formats other tools read: Kalibr ``imu.yaml``, MATLAB ``gyroparams``, ADEV CSV.

All functions return text or plain dicts; the notebooks write the files.

Unit bookkeeping (IEEE 952 coefficients, rate unit U):

* N in U·√s is the white-noise density in U/√Hz: 1 rad/s·√s = 1 (rad/s)/√Hz
  (deg/√s × π/180 gives rad/s/√Hz).
* K in U/√s is the density of the rate's random walk, in (U/s)/√Hz: for a
  gyro rad/s/√s = rad/s²/√Hz (Kalibr's unit) and MATLAB calls the same number
  "(rad/s)·√Hz"; for an accelerometer m/s²/√s = m/s³/√Hz.
* B (bias instability) is in U. It is a flicker floor, not a random walk, and
  has no Kalibr field (imu_utils' habit of writing it into
  ``*_random_walk`` is wrong by orders of magnitude and in kind).

References
----------
Kalibr wiki, "IMU Noise Model" (ethz-asl/kalibr); MathWorks ``gyroparams``
(Navigation / Sensor Fusion and Tracking Toolboxes); IEEE Std 952-1997 Annex C.
"""

from __future__ import annotations

import json
import math
import re
from collections.abc import Mapping, Sequence

import numpy as np
import pandas as pd

from imuchar_helpers.analysis.allan import AllanResult
from imuchar_helpers.analysis.noise_terms import UNIT_SYSTEMS, sensor_kind
from imuchar_helpers.errors import ImucharError, positive_number
from imuchar_helpers.terms import TermSet
from imuchar_helpers.units import STANDARD_GRAVITY_M_S2

DEG_TO_RAD = math.pi / 180.0

#: rate unit -> factor from the raw coefficient's angle/velocity unit to SI (rad or m)
TO_SI = {"deg/s": DEG_TO_RAD, "rad/s": 1.0, "m/s²": 1.0}


def _per_axis(terms, kind: str, where: str) -> list[tuple[str, TermSet]]:
    """Normalize one TermSet, a sequence (x, y, z) or a mapping {axis: TermSet} to [(axis, terms)]."""
    if isinstance(terms, TermSet):
        items = [("(one set for all axes)", terms)]
    elif isinstance(terms, Mapping):
        items = [(str(axis), value) for axis, value in terms.items()]
    elif isinstance(terms, Sequence) and not isinstance(terms, str):
        names = ("x", "y", "z") if len(terms) == 3 else tuple(str(i) for i in range(len(terms)))
        items = list(zip(names, terms))
    else:
        raise ImucharError(
            f"{where}: expected a TermSet (one, a list per axis or a dict per axis), got {type(terms).__name__}")
    if not items:
        raise ImucharError(f"{where}: no {kind} noise terms given")
    for axis, value in items:
        if not isinstance(value, TermSet) or value.rate_unit not in UNIT_SYSTEMS:
            raise ImucharError(f"{where}: {kind} axis {axis} is a {type(value).__name__}, not noise terms (a TermSet)")
        if sensor_kind(value) != kind:
            raise ImucharError(f"{where}: {kind} axis {axis} has rate unit {value.rate_unit!r}; pass {kind} terms here")
    return items


def worst_axis(items, symbol: str, where: str) -> dict:
    """Largest value over the axes of one coefficient, in SI, with where it came from.

    An unresolved axis contributes its upper bound (flagged). An axis with
    neither is an error: leaving it out would silently understate the noise.
    """
    candidates = []
    for axis, terms in items:
        term = terms[symbol]
        to_si = TO_SI[terms.rate_unit]
        if term.resolved:
            candidates.append((float(term.value) * to_si, axis, "value", terms.method, term.reason))
        elif term.upper is not None:
            candidates.append((float(term.upper) * to_si, axis, "upper bound", terms.method, term.reason))
        else:
            raise ImucharError(
                f"{where}: {symbol} on axis {axis} is not resolved and has no upper bound ({term.reason}); "
                f"give a datasheet value instead"
            )
    value, axis, kind, method, reason = max(candidates, key=lambda c: c[0])
    return {
        "value": value,
        "axis": axis,
        "kind": kind,
        "method": method,
        "reason": reason,
        "any_bound": any(c[2] == "upper bound" for c in candidates),
    }


_ASCII = str.maketrans({"τ": "tau", "½": "1/2", "−": "-", "≤": "<=", "√": "sqrt", "±": "+/-", "²": "^2", "³": "^3",
                        "–": "-", "×": "x", "σ": "sigma", "…": "..."})


def ascii_text(text: str) -> str:
    """Plain ASCII, so that any YAML reader (Kalibr on Python 2 included) takes the comments."""
    return text.translate(_ASCII).encode("ascii", "replace").decode("ascii")


def _yaml_float(value: float) -> str:
    return f"{value:.6e}"


def kalibr_imu_yaml(gyro_terms, accel_terms, update_rate_hz: float, *, rostopic: str = "/imu0", header=(),
                    measured_rate_hz: float | None = None) -> str:
    """Kalibr ``imu.yaml`` (continuous-time noise densities and bias random walks).

    Parameters
    ----------
    gyro_terms : TermSet or sequence or mapping of TermSet
        Gyro noise terms (rate unit "deg/s" or "rad/s"), one per axis.
    accel_terms : TermSet or sequence or mapping of TermSet
        Accelerometer noise terms (rate unit "m/s²"), one per axis.
    update_rate_hz : float
        IMU sampling rate, Hz (Kalibr discretizes the densities with it): the nominal rate
        (:func:`imuchar_helpers.analysis.timing.nominal_rate_hz`), not a mean that dropouts lower.
    rostopic : str, default "/imu0"
        ROS topic of the IMU (a bag's topic, or the layout's ``ros_topic``); quoted when YAML needs it.
    measured_rate_hz : float, optional
        The record's measured mean rate, Hz, written beside ``update_rate`` in a comment.
    header : sequence of str
        Lines put first as comments (the run, the model, whether it fits).

    Returns
    -------
    str
        YAML text with ``gyroscope_noise_density`` [rad/s/√Hz] = N,
        ``gyroscope_random_walk`` [rad/s²/√Hz] = K,
        ``accelerometer_noise_density`` [m/s²/√Hz] = N,
        ``accelerometer_random_walk`` [m/s³/√Hz] = K, ``update_rate`` [Hz],
        ``rostopic``, and comments stating units, method and aggregation.

    Notes
    -----
    Axis aggregation: Kalibr takes one value per sensor, so each field is the
    **worst (largest) axis**, which keeps the filter from trusting any axis
    more than it deserves; the axis is named in a comment.

    Missing terms: a random walk K that was not resolved (common: a few-hour
    record rarely shows the +½ slope) is replaced by its **upper bound**
    (model-free, from the ADEV confidence band), and a comment says so: the
    filter is then conservative, never over-confident. The bias-instability
    floor is given as a comment only, never in a random-walk field.
    """
    where = "kalibr_imu_yaml"
    rate = positive_number(update_rate_hz, f"{where}: update_rate_hz [Hz]")
    gyro = _per_axis(gyro_terms, "gyro", where)
    accel = _per_axis(accel_terms, "accel", where)

    fields = [
        ("accelerometer_noise_density", accel, "N", "m/s^2/sqrt(Hz)", "white noise density (VRW) N, continuous-time"),
        ("accelerometer_random_walk", accel, "K", "m/s^3/sqrt(Hz)", "bias random walk K (+1/2 slope), continuous-time"),
        ("gyroscope_noise_density", gyro, "N", "rad/s/sqrt(Hz)", "white noise density (ARW) N, continuous-time"),
        ("gyroscope_random_walk", gyro, "K", "rad/s^2/sqrt(Hz)", "bias random walk K (+1/2 slope), continuous-time"),
    ]
    lines = [f"# {' '.join(str(line).split())}" for line in header] + [
        "# Kalibr IMU noise model (imu.yaml), from IEEE Std 952 Allan-variance terms (imuchar).",
        "# Units: noise densities N in [unit/sqrt(Hz)] (= N in unit*sqrt(s)); random walks K in [unit/s/sqrt(Hz)].",
        "# Axis aggregation: each value is the worst (largest) axis of its sensor; the axis is named per line.",
        "# Bias instability (flicker floor B) is NOT a random walk and has no field here; it is listed as a comment.",
    ]
    body = []
    for name, items, symbol, unit, label in fields:
        pick = worst_axis(items, symbol, where)
        note = f"{label}; axis {pick['axis']}; {pick['method']}"
        if pick["kind"] == "upper bound":
            lines.append(
                f"# {name}: {symbol} is not resolved on axis {pick['axis']} ({pick['reason']}). "
                f"Written is its conservative UPPER BOUND, not a measurement."
            )
            note += "; CONSERVATIVE UPPER BOUND"
        elif pick["any_bound"]:
            note += "; other axes unresolved, their upper bounds are smaller"
        body.append(f"{name}: {_yaml_float(pick['value'])}  # [{unit}] {note}")
    body.append(f"rostopic: "
                f"{rostopic if re.fullmatch(r'[A-Za-z0-9_/~]+', str(rostopic)) else json.dumps(str(rostopic))}")
    body.append(f"update_rate: {rate:.6g}  # [Hz] nominal" + (f" (the rate the median step rounds to); measured mean "
                                                            f"{measured_rate_hz:.6g} Hz" if measured_rate_hz else ""))

    for label, items, unit in (("gyro", gyro, "rad/s"), ("accel", accel, "m/s^2")):
        floors = []
        for axis, terms in items:
            term = terms["B"]
            to_si = TO_SI[terms.rate_unit]
            floors.append(f"{axis} {term.value * to_si:.3e}" if term.resolved else f"{axis} not resolved")
        lines.append(f"# {label} bias instability B [{unit}] (information only): " + ", ".join(floors))
    return ascii_text("\n".join(lines + body) + "\n")


_MATLAB = {
    # kind: (function, rate unit in SI, SI factor of the caller's rate unit, units of each property)
    "gyro": ("gyroparams", "rad/s", DEG_TO_RAD, {
        "MeasurementRange": "rad/s", "Resolution": "(rad/s)/LSB", "ConstantBias": "rad/s", "AxesMisalignment": "%",
        "NoiseDensity": "(rad/s)/sqrt(Hz)", "BiasInstability": "rad/s", "RandomWalk": "(rad/s)*sqrt(Hz)"}),
    "accel": ("accelparams", "m/s^2", 1.0, {
        "MeasurementRange": "m/s^2", "Resolution": "(m/s^2)/LSB", "ConstantBias": "m/s^2", "AxesMisalignment": "%",
        "NoiseDensity": "(m/s^2)/sqrt(Hz)", "BiasInstability": "m/s^2", "RandomWalk": "(m/s^2)*sqrt(Hz)"}),
}


def _matlab_params(terms, kind: str, *, constant_bias, resolution, measurement_range, axes_misalignment_pct,
                   where: str) -> dict:
    """Shared body of :func:`matlab_gyroparams` and :func:`matlab_accelparams`
    (inputs already in the caller's units).
    """
    _, _, to_si_rate, _ = _MATLAB[kind]
    items = _per_axis(terms, kind, where)
    if len(items) == 1:
        items = [(axis, items[0][1]) for axis in ("x", "y", "z")]
    if len(items) != 3:
        raise ImucharError(f"{where}: need one TermSet or three (x, y, z), got {len(items)}")
    comments = []
    per_term = {}
    for field_name, symbol in (("NoiseDensity", "N"), ("BiasInstability", "B"), ("RandomWalk", "K")):
        values = []
        for axis, axis_terms in items:
            term = axis_terms[symbol]
            to_si = TO_SI[axis_terms.rate_unit]
            if term.resolved:
                values.append(float(term.value) * to_si)
                if symbol == "K":
                    comments.append(f"{field_name} axis {axis}: K resolved, the {axis_terms.method} value")
            elif symbol == "N":
                raise ImucharError(f"{where}: white noise N on axis {axis} is not resolved ({term.reason})")
            elif symbol == "K" and term.upper is not None:
                values.append(float(term.upper) * to_si)
                comments.append(f"{field_name} axis {axis}: K not resolved; its UPPER BOUND "
                                f"{float(term.upper) * to_si:.3e} is written (conservative), not a measurement")
            else:
                values.append(0.0)
                bound = "no upper bound" if term.upper is None else f"upper bound {float(term.upper) * to_si:.3e}"
                comments.append(f"{field_name} axis {axis}: {symbol} not resolved ({bound}); set to 0")
        per_term[field_name] = values

    bias = np.broadcast_to(np.asarray(constant_bias, dtype=float), (3,)) * to_si_rate
    if not np.all(np.isfinite(bias)):
        raise ImucharError(f"{where}: the constant bias must be finite, got {constant_bias!r}")
    resolution_si = 0.0 if resolution is None else float(resolution) * to_si_rate
    if resolution_si < 0:
        raise ImucharError(f"{where}: the resolution must be ≥ 0, got {resolution!r}")
    range_si = math.inf if measurement_range is None else float(measurement_range) * to_si_rate
    if not range_si > 0:
        raise ImucharError(f"{where}: the range must be > 0, got {measurement_range!r}")
    misalignment = 100.0 * np.eye(3) if axes_misalignment_pct is None else np.asarray(axes_misalignment_pct,
                                                                                      dtype=float)
    if misalignment.shape != (3, 3):
        raise ImucharError(f"{where}: axes_misalignment_pct must be 3×3 (percent), got shape {misalignment.shape}")
    return {
        "MeasurementRange": range_si,
        "Resolution": resolution_si,
        "ConstantBias": [float(v) for v in bias],
        "AxesMisalignment": misalignment.tolist(),
        "NoiseDensity": per_term["NoiseDensity"],
        "BiasInstability": per_term["BiasInstability"],
        "RandomWalk": per_term["RandomWalk"],
        "_comments": comments,
    }


def matlab_gyroparams(
    gyro_terms,
    *,
    constant_bias_deg_s,
    resolution_deg_s=None,
    range_deg_s=None,
    axes_misalignment_pct=None,
) -> dict:
    """Parameters for MATLAB's ``gyroparams`` (imuSensor), in its SI units.

    Parameters
    ----------
    gyro_terms : TermSet or sequence of three TermSet (x, y, z)
        Gyro noise terms (rate unit "deg/s" or "rad/s"). One set is used
        for all three axes.
    constant_bias_deg_s : float or sequence of 3 floats
        Constant (turn-on) bias, deg/s (e.g. the static-test mean per axis).
    resolution_deg_s : float, optional
        Output resolution, (deg/s)/LSB. Default 0 (MATLAB's: no quantization).
    range_deg_s : float, optional
        Measurement range, deg/s. Default Inf (MATLAB's: no saturation).
    axes_misalignment_pct : array_like (3, 3), optional
        Axes skew in percent. Default 100·I (perfect alignment in the 3×3
        convention of current releases, whose diagonal is each axis's own
        gain; releases before R2022a take a 3-vector with 0 for aligned).

    Returns
    -------
    dict
        ``NoiseDensity`` (rad/s)/√Hz = N, ``BiasInstability`` rad/s = B,
        ``RandomWalk`` (rad/s)·√Hz = K (each a 3-element list), ``ConstantBias``
        rad/s (3-list), ``Resolution`` (rad/s)/LSB, ``MeasurementRange`` rad/s,
        ``AxesMisalignment`` (3×3 list, %), and ``_comments`` (list of str, not
        a gyroparams property) saying for every K whether it is resolved or a bound.

    Notes
    -----
    K is never 0 where the terms resolve or bound it: a resolved K is written
    as is, an unresolved one as its upper bound (conservative), each with a
    comment. An unresolved B is set to 0 (MATLAB's default, "no such noise")
    with its upper bound in ``_comments``; an unresolved N (white noise
    missing) is an error, since it always exists.
    """
    return _matlab_params(gyro_terms, "gyro", constant_bias=constant_bias_deg_s, resolution=resolution_deg_s,
                          measurement_range=range_deg_s, axes_misalignment_pct=axes_misalignment_pct,
                          where="matlab_gyroparams")


def matlab_accelparams(
    accel_terms,
    *,
    constant_bias_m_s2,
    resolution_m_s2=None,
    range_m_s2=None,
    axes_misalignment_pct=None,
) -> dict:
    """Parameters for MATLAB's ``accelparams`` (imuSensor), in m/s² units; as :func:`matlab_gyroparams`.

    ``NoiseDensity`` (m/s²)/√Hz = N, ``BiasInstability`` m/s² = B,
    ``RandomWalk`` (m/s²)·√Hz = K, ``ConstantBias`` m/s² (remove gravity
    first: at rest the mean holds 1 g on the vertical axis), ``Resolution``
    (m/s²)/LSB, ``MeasurementRange`` m/s².
    """
    return _matlab_params(accel_terms, "accel", constant_bias=constant_bias_m_s2, resolution=resolution_m_s2,
                          measurement_range=range_m_s2, axes_misalignment_pct=axes_misalignment_pct,
                          where="matlab_accelparams")


def export_resolution(sensor: str, datasheet, measured_lsbs) -> tuple[float | None, str]:
    """The ``Resolution`` every export and chapter writes: (LSB in deg/s or m/s², where it came from).

    The datasheet's LSB where it states one, else the largest LSB measured in the recorded values (the Allan
    chapter's ``resolution.lsb`` per axis, None where the data look continuous), else None (MATLAB's 0, "none").
    The Allan chapter's ``gyroparams``/``accelparams`` and the gyro-model chapter's measured set both call this,
    so they carry one number.
    """
    if datasheet is not None:
        value = datasheet.gyro_resolution_deg_s if sensor == "gyro" else (
            None if datasheet.accel_resolution_mg is None
            else datasheet.accel_resolution_mg * STANDARD_GRAVITY_M_S2 * 1e-3)
        if value is not None:
            return float(value), f"the datasheet's LSB ({datasheet.path or datasheet.name})"
    measured = [float(v) for v in measured_lsbs if v is not None]
    if measured:
        return max(measured), "the LSB measured in the recorded values"
    return None, "unknown (no datasheet value, no quantization found in the data): 0, MATLAB's 'none'"


def terms_beyond_params(axes, selected, gauss_markov, *, unit: str) -> list[str]:
    """The published terms MATLAB's ``gyroparams``/``accelparams`` have no property for, one phrase each.

    ``selected`` holds each axis's published terms (a :class:`~imuchar_helpers.terms.TermSet`; its resolved Q and R
    are named) and ``gauss_markov`` each axis's Gauss-Markov terms (σ as ``value`` in ``unit``, and ``tau_c_s``).
    """
    words = {"Q": "quantization Q", "R": "ramp R"}
    out = []
    for axis, terms, processes in zip(axes, selected, gauss_markov):
        out += [f"{axis} {words[s]} {terms[s].value:.4g} {terms[s].unit}" for s in ("Q", "R") if terms[s].resolved]
        out += [f"{axis} Gauss-Markov {k} (sigma {gm.value:.4g} {unit}, tau_c {gm.tau_c_s:.4g} s)"
                for k, gm in enumerate(processes, start=1)]
    return out


def _matlab_number(value: float) -> str:
    if math.isinf(value):
        return "Inf" if value > 0 else "-Inf"
    return f"{value:.9g}"


def _matlab_value(value) -> str:
    array = np.asarray(value, dtype=float)
    if array.ndim == 0:
        return _matlab_number(float(array))
    if array.ndim == 1:
        return "[" + " ".join(_matlab_number(v) for v in array) + "]"
    return "[" + "; ".join(" ".join(_matlab_number(v) for v in row) for row in array) + "]"


def matlab_params_script(params: dict, *, kind: str = "gyro", header=()) -> str:
    """A MATLAB snippet ``params = gyroparams('Name', value, ...);`` (or ``accelparams``) to paste.

    Parameters
    ----------
    params : dict
        From :func:`matlab_gyroparams` or :func:`matlab_accelparams`; keys
        starting with ``_`` become comments.
    kind : {"gyro", "accel"}
        Which MATLAB object.
    header : sequence of str
        Comment lines put first (the run, the model, whether it fits).

    Returns
    -------
    str
        MATLAB code with unit comments.
    """
    if kind not in _MATLAB:
        raise ImucharError(f"matlab_params_script: kind={kind!r}; use 'gyro' or 'accel'")
    function, _, _, units = _MATLAB[kind]
    names = [name for name in params if not name.startswith("_")]
    unknown = [name for name in names if name not in units]
    if unknown:
        raise ImucharError(f"matlab_params_script: unknown {function} properties {unknown}; use matlab_{function}()")
    lines = [f"% {' '.join(str(line).split())}" for line in header]
    lines.append(f"% {'Gyroscope' if kind == 'gyro' else 'Accelerometer'} parameters from IEEE Std 952 Allan-variance "
                 "terms (imuchar); axes x y z.")
    lines += [f"% {comment}" for comment in params.get("_comments", [])]
    lines.append(f"params = {function}( ...")
    for k, name in enumerate(names):
        end = ", ..." if k < len(names) - 1 else ");"
        lines.append(f"    '{name}', {_matlab_value(params[name])}{end}  % {units[name]}")
    return ascii_text("\n".join(lines) + "\n")


def matlab_gyroparams_script(params: dict, *, header=()) -> str:
    """:func:`matlab_params_script` for ``gyroparams``."""
    return matlab_params_script(params, kind="gyro", header=header)


def allan_csv(results_by_device: Mapping, *, channel_names=("x", "y", "z"), unit: str = "deg/s") -> str:
    """ADEV curves of several devices as one tidy CSV (via :meth:`AllanResult.to_frame`).

    Parameters
    ----------
    results_by_device : mapping of str to AllanResult
        One result per device, channels in ``channel_names`` order.
    channel_names : sequence of str
        Names of the result's channels (a 1-D result takes the first name).
    unit : str
        Unit of the ADEV columns, written in a ``unit`` column.

    Returns
    -------
    str
        CSV text with columns ``device, channel, tau_s, adev, adev_lower,
        adev_upper, n_terms, edf, unit``.
    """
    frames = []
    for device, result in results_by_device.items():
        if not isinstance(result, AllanResult):
            raise ImucharError(f"allan_csv: device {device!r} maps to a {type(result).__name__}, not an AllanResult")
        names = list(channel_names)[: result.n_channels]
        frame = result.to_frame(names)
        frame.insert(0, "device", str(device))
        frame["unit"] = unit
        frames.append(frame)
    if not frames:
        raise ImucharError("allan_csv: no results given")
    return pd.concat(frames, ignore_index=True).to_csv(index=False, float_format="%.10g")
