"""The noise exports for the estimators people run, and the chapter's table of them.

One measured model (the Allan chapter's selected model, and its overbound) becomes,
per device, one file per program under ``exports/`` in a best-fit and an overbound
variant: OpenVINS's ``kalibr_imu_chain.yaml``, VINS-Mono/Fusion, ORB-SLAM3, OKVIS,
GTSAM, PX4 EKF2, ArduPilot EKF3, ``sensor_msgs/Imu`` covariances for
robot_localization, MATLAB ``factorIMUParameters``/``insfilterErrorState`` and
KF-GINS's Gauss-Markov form. The conventions and their citations live in
:mod:`imuchar_helpers.analysis.filter_conventions`; this module picks the numbers
out of the chapter's analyses, writes them with a header naming the run, the model,
whether it fits and every field's convention, and builds the table the chapter ends with.
"""

from __future__ import annotations

import pandas as pd

from imuchar_helpers.analysis.filter_conventions import (
    PROGRAMS,
    SOURCES,
    Field,
    SensorNoise,
    ardupilot_rate,
    floor_tau,
    program_fields,
    px4_rate,
)
from imuchar_helpers.chapters.exports import DEG_TO_RAD, TO_SI, ascii_text, worst_axis
from imuchar_helpers.errors import ImucharError
from imuchar_helpers.units import STANDARD_GRAVITY_M_S2

VARIANTS = {"best": "", "overbound": "_overbound"}
#: program -> (file suffix, comment mark)
FILES = {
    "kalibr": ("kalibr_imu_chain.yaml", "#"), "vins": ("vins.yaml", "#"), "orbslam3": ("orbslam3.yaml", "#"),
    "okvis": ("okvis.yaml", "#"), "gtsam": ("gtsam.py", "#"), "px4": ("px4.params",
                                                                      "#"), "ardupilot": ("ardupilot.param", "#"),
    "ros": ("ros_imu_covariance.yaml", "#"), "matlab_factor": ("matlab_filters.m",
                                                               "%"), "matlab_ins": ("matlab_filters.m", "%"),
    "kfgins": ("kfgins.yaml", "#"),
}
#: One short note per program, for the chapter.
NOTES = {
    "kalibr": "continuous-time densities N and K; OpenVINS reads the same numbers from `kalibr_imu_chain.yaml` and "
              "discretises them itself (σ²/dt for the white noise, σ²·dt for the bias walk).",
    "vins": "`acc_n`/`gyr_n` are per-sample standard deviations of the two end samples of each midpoint step, so they "
            "are N·√(2f), not the density: pasting Kalibr's N makes VINS √(2f) (20× at 200 Hz) over-confident. "
            "`acc_w`/`gyr_w` are K·√f.",
    "orbslam3": "Kalibr's densities; ORB-SLAM3 multiplies the noise by √`IMU.Frequency` and divides the walk by it, so "
                "`IMU.Frequency` must be the rate it really receives.",
    "okvis": "continuous densities (`_c`); `g_max`/`a_max` are the datasheet's saturation limits where the run names a "
             "datasheet.",
    "gtsam": "continuous covariances N²·I and K²·I; GTSAM divides the measurement covariance by dt and multiplies the "
             "bias covariance by dt. `integrationCovariance` is not an IMU property.",
    "px4": "standard deviations per EKF step: N·√f and K·√f at the EKF's rate (EKF2_PREDICT_US, 100 Hz by default), "
           "not the IMU's. The defaults (0.015 rad/s for EKF2_GYR_NOISE) also absorb vibration and model error: on a "
           "vehicle the sensor's value is a floor.",
    "ardupilot": "as PX4: N·√f and K·√f at EKF3's step (EKF_TARGET_DT, 12 ms, 83.3 Hz); the bias state is a "
                 "delta-angle bias, the parameter its rate.",
    "ros": "a per-message variance N²·f at the topic rate (the white part only; robot_localization has no IMU bias "
           "state, so remove the bias or let another node estimate it).",
    "matlab_factor": "per-sample variances at `SampleRate`: N²·f for the noise, K²/f for the bias step; "
                     "`factorIMUParameters` requires SampleRate ≥ 100 Hz.",
    "matlab_ins": "the same per-sample variances for `insfilterErrorState`/`insfilterMARG` at `IMUSampleRate`.",
    "kfgins": "`arw`/`vrw` are N in deg/√h and m/s/√h; the bias is one first-order Gauss-Markov process (`gbstd`, "
              "`abstd`, `corrtime`) mapped from the model's Gauss-Markov term, else its flicker floor, else its random "
              "walk, by the rule in the file; there is no random-walk field.",
}


def _num(value: float) -> str:
    """The printed form of every number (files and table alike)."""
    return f"{value:.6e}"


def _gm_si(gm, sensor: str) -> tuple[float, float]:
    return (gm.value * (DEG_TO_RAD if sensor == "gyro" else 1.0), gm.tau_c_s)


def sensor_noise(analysis, variant: str = "best") -> SensorNoise:
    """One sensor's SI terms for the filters, each the worst axis (:func:`imuchar_helpers.chapters.exports.worst_axis`).

    ``variant`` "best" reads the published (selected-model) terms with their flicker
    floor and Gauss-Markov terms; "overbound" the overbounding model's N, K and
    Gauss-Markov terms (it covers the floor by inflation and keeps no B).
    """
    if variant not in VARIANTS:
        raise ImucharError(f"sensor_noise: variant {variant!r}; use 'best' or 'overbound'")
    terms = analysis.selected if variant == "best" else analysis.overbound_terms
    items = list(zip(analysis.axes, terms))
    where = f"filter exports, {analysis.device} {analysis.sensor} ({variant})"
    white = worst_axis(items, "N", where)
    try:
        walk = worst_axis(items, "K", where)
    except ImucharError:
        walk = None
    to_si = TO_SI[terms[0].rate_unit]
    flicker, floor_at = None, None
    if variant == "best":
        resolved = [(float(t["B"].value) * to_si, i) for i, t in enumerate(terms) if t["B"].resolved]
        if resolved:
            flicker, i = max(resolved)
            n_i = terms[i]["N"].value
            k_i = terms[i]["K"].value if terms[i]["K"].resolved else None
            floor_at = floor_tau(float(n_i) * to_si, flicker, None if k_i is None else float(k_i) * to_si,
                                 analysis.model[i].tau_range_s)
    models = analysis.model if variant == "best" else analysis.bound
    gms = tuple(_gm_si(gm, analysis.sensor) for m in models for gm in m.gauss_markov)
    horizon = max(float(m.tau_range_s[1]) for m in analysis.model)
    return SensorNoise(analysis.sensor, white["value"], None if walk is None else walk["value"],
                       bool(walk and walk["kind"] == "upper bound"), flicker, gms, floor_at, horizon,
                       axis=f"N {white['axis']}" + ("" if walk is None else f", K {walk['axis']}"))


def _noise_or_reason(analysis, variant: str) -> tuple[SensorNoise | None, str]:
    """(the sensor's terms, "") or (None, why not): a sensor whose white noise is neither resolved nor bounded
    is left out.
    """
    if analysis is None:
        return None, ""
    try:
        return sensor_noise(analysis, variant), ""
    except ImucharError as error:
        return None, f"{analysis.device} {analysis.sensor} left out of the filter exports: {error}"


def _rates(sensor_rate: float, filter_rate_hz: float) -> dict[str, float]:
    """The rate each program discretises at: ``filter_rate_hz`` when set, else the sensor's
    (the autopilots' own steps).
    """
    chosen = float(filter_rate_hz) if filter_rate_hz else None
    out = {p: chosen or sensor_rate for p in PROGRAMS}
    if chosen is None:
        out["px4"], out["ardupilot"] = px4_rate(sensor_rate), ardupilot_rate(sensor_rate)
    return out


def device_fields(gyro, accel, *, variant: str = "best", filter_rate_hz: float = 0.0,
                  datasheet=None) -> dict[str, list[Field]]:
    """``{program: fields}`` for one device from its gyro and accelerometer analyses (either may be None)."""
    present = [a for a in (gyro, accel) if a is not None]
    if not present:
        raise ImucharError("device_fields: the device has neither a gyro nor an accelerometer")
    sensor_rate = float(present[0].fs_hz)
    g, _ = _noise_or_reason(gyro, variant)
    a, _ = _noise_or_reason(accel, variant)
    g_max = (None if datasheet is None or datasheet.gyro_range_deg_s is None
             else datasheet.gyro_range_deg_s * DEG_TO_RAD)
    a_max = (None if datasheet is None or datasheet.accel_range_g is None
             else datasheet.accel_range_g * STANDARD_GRAVITY_M_S2)
    rates = _rates(sensor_rate, filter_rate_hz)
    return {p: program_fields(p, g, a, rates[p], g_max=g_max, a_max=a_max) for p in PROGRAMS}


# --------------------------------------------------------------------------- rendering


def _comment(field: Field) -> str:
    parts = [f"[{field.unit}]", field.convention, f"= {field.formula}"]
    if field.note:
        parts.append(field.note)
    return "; ".join(parts)


def _yaml_line(field: Field, indent: str = "", vector: int = 0) -> str:
    if field.value is None:
        return f"{indent}# {field.name}: (no value: {field.note or 'not in the model'})"
    value = _num(field.value)
    if vector == 3:
        value = f"[{value}, {value}, {value}]"
    elif vector == 9:
        zero = "0.0"
        value = f"[{value}, {zero}, {zero}, {zero}, {value}, {zero}, {zero}, {zero}, {value}]"
    return f"{indent}{field.name}: {value}  # {_comment(field)}"


def _rate_lines(program: str, fields: list[Field], sensor_rate: float, mark: str) -> list[str]:
    rates = {f.rate_hz for f in fields if f.rate_hz is not None and f.role}
    lines = []
    for rate in sorted(rates):
        if abs(rate - sensor_rate) > 1e-9 * sensor_rate:
            lines.append(f"Rate: the values assume {rate:.6g} Hz, not the sensor's {sensor_rate:.6g} Hz. At another "
                         "rate f', recompute from each formula (N*sqrt(f) scales by sqrt(f'/f), N^2*f by f'/f, K^2/f "
                         "by f/f').")
        else:
            lines.append(f"Rate: the values assume the sensor's rate, {rate:.6g} Hz; if the program receives another "
                         f"rate, recompute from each field's formula (manifest option [runs.allan] filter_rate_hz).")
    if not rates:
        lines.append("Rate: the densities do not depend on the rate; the program discretises them at the rate field "
                     "given.")
        given = {f.rate_hz for f in fields if f.rate_hz is not None and not f.role}
        if any(abs(rate - sensor_rate) > 1e-9 * sensor_rate for rate in given):
            lines.append(f"Rate: the rate field is the manifest's filter_rate_hz, not the sensor's {sensor_rate:.6g} "
                         f"Hz: it must be the rate the program really receives the IMU at.")
    return [f"{mark} {line}" for line in lines]


def _header(program: str, header: list[str], fields: list[Field], sensor_rate: float, mark: str) -> list[str]:
    lines = [f"{mark} {' '.join(str(line).split())}" for line in header]
    lines.append(f"{mark} {PROGRAMS[program]} noise parameters from IEEE Std 952 Allan-variance terms (imuchar).")
    lines.append(f"{mark} Convention (read in the program's own documentation and source): {SOURCES[program]}.")
    lines.append(f"{mark} Each value is the worst (largest) axis of its sensor.")
    lines += _rate_lines(program, fields, sensor_rate, mark)
    missing = sorted({"gyroscope" if f.sensor == "gyro" else "accelerometer" for f in fields
                      if f.value is None and f.note.startswith("missing")})
    if missing:
        lines.append(f"{mark} MISSING: no {' or '.join(missing)} terms for this device (none in the run, or left out "
                     f"above); those fields are left out (fill them from a datasheet).")
    return lines


def _openvins(fields, head, rate):
    body = ["%YAML:1.0 # need to specify the file type at the top!"] + head + [
        "imu0:", "  T_i_b:", "    - [1.0, 0.0, 0.0, 0.0]", "    - [0.0, 1.0, 0.0, 0.0]", "    - [0.0, 0.0, 1.0, 0.0]",
        "    - [0.0, 0.0, 0.0, 1.0]"]
    body += [_yaml_line(f, "  ") for f in fields if f.name != "update_rate"]
    body += ["  model: calibrated", "  rostopic: /imu0", "  time_offset: 0.0", f"  update_rate: {rate:.6g}  # [Hz]"]
    return body


def _simple_yaml(fields, head, *, indent="", block=None, vector=0, skip=()):
    body = list(head) + ([block] if block else [])
    body += [_yaml_line(f, indent, vector if f.role in ("white", "walk",
                                                        "gm_sigma") else 0) for f in fields if f.name not in skip]
    return body


def _gtsam(fields, head):
    body = list(head) + ['"""GTSAM PreintegrationParams / PreintegrationCombinedParams for this IMU (continuous '
                         'covariances)."""',
                         "import numpy as np", ""]
    for f in fields:
        body.append(f"{f.name} = {_num(f.value) if f.value is not None else 'None'}  # {_comment(f)}")
    body += ["", "", "def make_params(combined=True, gravity=9.81):",
             '    """The params object; gtsam is imported only here, so the numbers above load without it."""',
             "    import gtsam", "",
             "    cls = gtsam.PreintegrationCombinedParams if combined else gtsam.PreintegrationParams",
             "    params = cls.MakeSharedU(gravity)",
             "    params.setGyroscopeCovariance(gyroscopeCovariance * np.eye(3))",
             "    params.setAccelerometerCovariance(accelerometerCovariance * np.eye(3))",
             "    params.setIntegrationCovariance(1e-8 * np.eye(3))  # integration error, not an IMU property",
             "    if combined:",
             "        params.setBiasOmegaCovariance(biasOmegaCovariance * np.eye(3))",
             "        params.setBiasAccCovariance(biasAccCovariance * np.eye(3))",
             "    return params"]
    if any(f.value is None for f in fields):
        body.append("# Some fields are None above (see their comments): set them before calling make_params().")
    return body


def _px4(fields, head):
    body = list(head) + ["# Onboard parameters for Vehicle 1 (QGroundControl parameter file: Parameters > Tools > Load "
                         "from file)",
                         "#", "# MAV ID  COMPONENT ID  PARAM NAME  VALUE (FLOAT)"]
    for f in fields:
        body.append(f"# {f.name}: {_comment(f)}")
        body.append(f"1\t1\t{f.name}\t{_num(f.value)}\t9" if f.value is not None else f"# {f.name} not written "
                                                                                      f"({f.note})")
    return body


def _ardupilot(fields, head):
    body = list(head) + ["# ArduPilot parameter file (Mission Planner: Config > Full Parameter List > Load; MAVProxy: "
                         "param load)"]
    for f in fields:
        body.append(f"# {f.name}: {_comment(f)}")
        body.append(f"{f.name},{_num(f.value)}" if f.value is not None else f"# {f.name} not written ({f.note})")
    return body


def _matlab(factor, ins, head, rate):
    body = list(head)
    if rate < 100:
        body.append(f"% NOTE: factorIMUParameters requires SampleRate >= 100 Hz; this rate is {rate:.6g} Hz.")
    body.append(f"SampleRate = {rate:.6g};  % [Hz]")
    for f in factor:
        body.append(f"{f.name} = {_num(f.value) if f.value is not None else 'NaN'};  % {_comment(f)}")
    body += ["imuParams = factorIMUParameters(SampleRate=SampleRate, GyroscopeNoise=GyroscopeNoise*eye(3), ...",
             "    AccelerometerNoise=AccelerometerNoise*eye(3), GyroscopeBiasNoise=GyroscopeBiasNoise*eye(3), ...",
             "    AccelerometerBiasNoise=AccelerometerBiasNoise*eye(3));",
             f"% insfilterErrorState (and insfilterMARG) take the same per-sample variances ({SOURCES['matlab_ins']}):",
             "filt = insfilterErrorState(IMUSampleRate=SampleRate);"]
    for f in ins:
        body.append(f"filt.{f.name} = {f.name}*[1 1 1];")
    return body


def render(program: str, fields: list[Field], *, header: list[str], sensor_rate: float,
           extra: list[Field] | None = None) -> str:
    """The text of one program's file (ASCII, comments first)."""
    mark = FILES[program][1]
    head = _header(program, header, fields + (extra or []), sensor_rate, mark)
    rate = next((f.rate_hz for f in fields if f.rate_hz), sensor_rate)
    if program == "kalibr":
        body = _openvins(fields, head, rate)
    elif program == "vins":
        body = _simple_yaml(fields, head + ["# Paste into the '#imu parameters' block of the VINS config."])
    elif program == "orbslam3":
        body = _simple_yaml(fields, head + ["# Paste into the '# IMU noise' block of the ORB-SLAM3 settings file."])
    elif program == "okvis":
        body = _simple_yaml(fields, head, indent="    ", block="imu_parameters:")
    elif program == "gtsam":
        body = _gtsam(fields, head)
    elif program == "px4":
        body = _px4(fields, head)
    elif program == "ardupilot":
        body = _ardupilot(fields, head)
    elif program == "ros":
        body = _simple_yaml(fields, head + ["# Fill each sensor_msgs/Imu message's covariances with these (row-major "
                                            "3x3)."],
                            vector=9)
    elif program == "matlab_factor":
        body = _matlab(fields, extra or [], head, rate)
    elif program == "kfgins":
        body = _simple_yaml(fields, head + ["# gsstd/asstd (scale-factor stability) are not measured by a static Allan "
                                            "analysis: keep your own."], indent="  ", block="imunoise:", vector=3)
    else:
        raise ImucharError(f"render: unknown program {program!r}")
    return ascii_text("\n".join(body) + "\n")


def _axes_lines(*analyses) -> list[str]:
    """A line per sensor measured on fewer than three axes: which axes the values come from, which they stand for."""
    lines = []
    for analysis in analyses:
        if analysis is None or len(analysis.axes) >= 3:
            continue
        others = [axis for axis in ("x", "y", "z") if axis not in analysis.axes]
        word = "gyro" if analysis.sensor == "gyro" else "accelerometer"
        lines.append(f"AXES: the {word} was measured on axis {', '.join(analysis.axes)} only; where a program takes "
                     f"three axes, the value written for {', '.join(others)} is that of the measured axis, not a "
                     "measurement.")
    return lines


def device_filter_exports(device: str, gyro, accel, *, headers: dict, filter_rate_hz: float = 0.0,
                          datasheet=None) -> dict[str, str]:
    """Every filter export of one device, best fit and overbound:
    ``{"exports/<device>_<program><variant>.<ext>": text}``.

    Parameters
    ----------
    gyro, accel : SensorAllan or None
        The device's analyses (a device with one sensor writes what applies; its files say what is missing).
    headers : dict
        ``{"best": [lines], "overbound": [lines]}``: the run, the model, whether it fits (from the Allan chapter).
    filter_rate_hz : float
        The filter's rate, Hz (0: the sensor's; PX4 and ArduPilot then use their own EKF steps).
    datasheet : Datasheet, optional
        For OKVIS's saturation limits.
    """
    sensor_rate = float((gyro or accel).fs_hz)
    out = {}
    for variant, suffix in VARIANTS.items():
        reasons = [why for why in (_noise_or_reason(gyro, variant)[1], _noise_or_reason(accel, variant)[1]) if why]
        header = list(headers[variant]) + [f"LEFT OUT: {why}" for why in reasons] + _axes_lines(gyro, accel)
        fields = device_fields(gyro, accel, variant=variant, filter_rate_hz=filter_rate_hz, datasheet=datasheet)
        for program, program_fields_ in fields.items():
            if program == "matlab_ins":
                continue  # written with matlab_factor
            name, _ = FILES[program]
            stem, ext = name.rsplit(".", 1)
            extra = fields["matlab_ins"] if program == "matlab_factor" else None
            out[f"exports/{device}_{stem}{suffix}.{ext}"] = render(program, program_fields_, header=header,
                                                                   sensor_rate=sensor_rate, extra=extra)
    return out


# --------------------------------------------------------------------------- the chapter's table


def estimator_table(analyses: dict, *, filter_rate_hz: float = 0.0, datasheets: dict | None = None) -> pd.DataFrame:
    """One row per device, program and field: best-fit and overbound values as the files print them.

    Columns: device, program, field, best fit, overbound, unit, convention, formula,
    rate [Hz] (the rate the value assumes; blank for rate-free densities), file.
    """
    rows = []
    devices = list(dict.fromkeys(d for d, _ in analyses))
    for device in devices:
        gyro, accel = analyses.get((device, "gyro")), analyses.get((device, "accel"))
        sheet = (datasheets or {}).get(device)
        best = device_fields(gyro, accel, variant="best", filter_rate_hz=filter_rate_hz, datasheet=sheet)
        over = device_fields(gyro, accel, variant="overbound", filter_rate_hz=filter_rate_hz, datasheet=sheet)
        for program in PROGRAMS:
            stem, ext = FILES[program][0].rsplit(".", 1)
            for b, o in zip(best[program], over[program]):
                rows.append({"device": device, "program": PROGRAMS[program], "field": b.name,
                             "best fit": _num(b.value) if b.value is not None else "—",
                             "overbound": _num(o.value) if o.value is not None else "—", "unit": b.unit,
                             "convention": b.convention, "formula": b.formula,
                             "rate [Hz]": "" if b.rate_hz is None else f"{b.rate_hz:.6g}",
                             "file": f"{device}_{stem}[_overbound].{ext}"})
    return pd.DataFrame(rows)


def notes_markdown(filter_rate_hz: float = 0.0) -> str:
    """The chapter's short note per program, and which variant to use for what."""
    rate = (f"the manifest's `filter_rate_hz` = {filter_rate_hz:g} Hz" if filter_rate_hz else
            "the sensor's rate (PX4 and ArduPilot: their own EKF step); set `[runs.allan] filter_rate_hz` in the "
            "manifest for a filter that runs at another rate")
    lines = [f"Every value is the worst axis of its sensor; the rate assumed is {rate}. **Best fit** is the sensor as "
             "measured: use it to simulate the IMU or to compare units. **Overbound** is at or above the measured "
             "Allan deviation's upper bound at every τ: use it in a filter, which must never believe the sensor is "
             "better than it is (its inflation per term is in the overbound table above and in each file's header).",
             ""]
    lines += [f"- **{PROGRAMS[p]}**: {NOTES[p]}" for p in PROGRAMS]
    return "\n".join(lines)


def filter_exports_summary(table: pd.DataFrame) -> str:
    """One sentence: how many fields for how many devices, and how many the model cannot fill."""
    if table.empty:
        return "No filter export: the run has no gyro or accelerometer."
    empty = int((table["best fit"] == "—").sum())
    text = f"{len(table)} fields for {table['device'].nunique()} device(s) and {table['program'].nunique()} programs"
    return text + (f"; {empty} cannot be filled from the model (the files say why)." if empty else ".")
