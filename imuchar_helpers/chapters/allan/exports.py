"""The Allan chapter's export files per device: Kalibr, MATLAB and the estimators' (with their headers)."""

from __future__ import annotations

import numpy as np

from imuchar_helpers.chapters.allan.analysis import SensorAllan, record_s
from imuchar_helpers.chapters.allan.checks import distrust, tau_ranges_text
from imuchar_helpers.chapters.allan.names import RATE_UNIT, SENSOR_WORD
from imuchar_helpers.chapters.allan.terms import inflation_text, model_name
from imuchar_helpers.chapters.exports import (
    export_resolution,
    kalibr_imu_yaml,
    matlab_accelparams,
    matlab_gyroparams,
    matlab_params_script,
    terms_beyond_params,
)
from imuchar_helpers.chapters.filter_exports import device_filter_exports
from imuchar_helpers.chapters.short_record import is_short, length_text
from imuchar_helpers.units import STANDARD_GRAVITY_M_S2


def _fit_line(analysis: SensorAllan) -> str:
    parts = [f"{axis} {'fits' if m.fit_quality.adequate else 'does NOT fit'} (p = {m.fit_quality.p_value:.2g})"
             for axis, m in zip(analysis.axes, analysis.model)]
    return f"{SENSOR_WORD[analysis.sensor]}: " + ", ".join(parts)


def _axis_model(analysis: SensorAllan, i: int) -> str:
    """"x N+B+K", or on a short record "x N on tau = 0.05-0.8 s (selection N+K not published)"."""
    axis, model, region = analysis.axes[i], analysis.model[i], analysis.white_region(i)
    if region is None:
        return f"{axis} {model_name(model)}"
    return (f"{axis} {model_name(model)} on tau = {region.low_tau_s:.3g}-{region.high_tau_s:.3g} s (selection "
            f"{region.selection} not published)")


def export_header(run_id: str, analyses: list[SensorAllan], *, what: str) -> list[str]:
    """Comment lines for an export: the run, the model, whether it fits per axis, and which terms not to trust."""
    per_axis = "; ".join(f"{SENSOR_WORD[a.sensor]} " + ", ".join(_axis_model(a, i) for i in range(len(a.axes)))
                         for a in analyses)
    n_candidates = max((len(m.candidates) for a in analyses for m in a.model), default=0)
    white = any(a.white_region(i) is not None for a in analyses for i in range(len(a.axes)))
    how = ("white noise N alone where the curve follows -1/2 inside its 68 % band (a short record; see the Allan "
           "chapter)" if white else f"the selected noise model per axis (lowest information criterion among "
           f"{n_candidates} candidates; see the Allan chapter)")
    lines = [f"Run: {run_id}. {what}", f"Model: {how}: {per_axis}.",
             "Fit: " + "; ".join(_fit_line(a) for a in analyses) + "."]
    duration = min((record_s(a) for a in analyses), default=None)
    if duration is not None and is_short(duration):
        lines.append(f"SHORT RECORD ({length_text(duration)}): a short-record estimate; only the white noise N is "
                     "resolved, the random-walk fields are upper bounds (see the Allan chapter).")
    for a in analyses:
        for axis, model in zip(a.axes, a.model):
            names = distrust(model)
            if not model.fit_quality.adequate:
                ranges = tau_ranges_text(model.fit_quality.misfit_tau_s, sep="-") or "no single range"
                lines.append(f"DO NOT TRUST {SENSOR_WORD[a.sensor]} {axis}: {', '.join(names) or 'any term'} "
                             f"(the measured curve leaves the model at tau = {ranges}).")
    return lines


def device_exports(run_id: str, device: str, analyses: dict, *, constant_bias: dict, datasheet=None,
                   filter_rate_hz: float = 0.0, rostopic: str | None = None,
                   nominal_rate_hz: float | None = None) -> dict[str, str]:
    """Every export file of one device: ``{relative path: text}``.

    * ``exports/<device>_imu.yaml`` (Kalibr) with the published numbers, and
      ``exports/<device>_imu_overbound.yaml`` with the overbounding model, for
      a device with both sensors;
    * ``exports/<device>_gyroparams.m`` and ``exports/<device>_accelparams.m``
      (MATLAB) for three-axis sensors, with the selected K (or its bound),
      ``Resolution`` and ``MeasurementRange`` from the datasheet or else the
      measured LSB.

    Parameters
    ----------
    constant_bias : dict
        ``{sensor: per-axis mean}`` in deg/s and m/s² (gravity is removed from the accelerometer's here).
    filter_rate_hz : float
        The rate of the filter the exports of :mod:`imuchar_helpers.chapters.filter_exports` assume (0: the sensor's).
    rostopic : str, optional
        Kalibr's ``rostopic``: the bag's topic or the layout's ``ros_topic`` (default Kalibr's ``/imu0``).
    nominal_rate_hz : float, optional
        Kalibr's ``update_rate`` (:func:`imuchar_helpers.analysis.timing.nominal_rate_hz`); the analysis rate is
        written beside it as the measured mean. Default: the analysis rate.
    """
    gyro, accel = analyses.get((device, "gyro")), analyses.get((device, "accel"))
    out: dict[str, str] = {}
    present = [a for a in (gyro, accel) if a is not None]
    if present:
        inflation = "; ".join(f"{SENSOR_WORD[a.sensor]} {axis}: " + ", ".join(f"{k} {inflation_text(v)}" for k,
                                                                              v in b.inflation.items())
                              for a in present for axis, b in zip(a.axes, a.bound))
        headers = {"best": export_header(run_id, present, what="The published terms (metrics.json), best fit."),
                   "overbound": export_header(run_id, present, what="The OVERBOUNDING model for filters: its Allan "
                                                                    "deviation "
                                              "is at or above the measured curve's upper confidence bound at every "
                                              "fitted tau.")
                   + [f"Inflation over the best fit: {inflation}."]}
        out.update(device_filter_exports(device, gyro, accel, headers=headers, filter_rate_hz=filter_rate_hz,
                                         datasheet=datasheet))
    if gyro and accel:
        out.update(_kalibr_exports(run_id, device, gyro, accel, rostopic=rostopic, nominal_rate_hz=nominal_rate_hz))
    skipped = []
    for analysis in (gyro, accel):
        if analysis is None or len(analysis.axes) != 3:
            continue  # MATLAB's gyroparams/accelparams are three-axis objects
        written = _matlab_export(run_id, device, analysis, constant_bias=constant_bias, datasheet=datasheet)
        if isinstance(written, str):
            skipped.append(written)
        else:
            out[written[0]] = written[1]
    if skipped:
        out[f"exports/{device}_not_exported.txt"] = "\n".join(
            [f"Run {run_id}, device {device}: exports not written, and why."] + skipped) + "\n"
    return out


def _kalibr_exports(run_id: str, device: str, gyro: SensorAllan, accel: SensorAllan, *, rostopic: str | None,
                    nominal_rate_hz: float | None) -> dict[str, str]:
    """Kalibr's ``<device>_imu.yaml`` (the published terms) and ``<device>_imu_overbound.yaml`` (the overbound)."""
    kalibr = {"rostopic": rostopic or "/imu0", "measured_rate_hz": gyro.fs_hz if gyro else None}
    update_rate = nominal_rate_hz or (gyro.fs_hz if gyro else None)
    out = {}
    both = [gyro, accel]
    out[f"exports/{device}_imu.yaml"] = kalibr_imu_yaml(
        gyro.selected, accel.selected, update_rate, header=export_header(run_id, both, what="The published terms "
                                                                                            "(metrics.json)."),
        **kalibr)
    factors = "; ".join(f"{SENSOR_WORD[a.sensor]} {axis}: " + ", ".join(f"{k} {inflation_text(v)}" for k,
                                                                        v in b.inflation.items())
                        for a in both for axis, b in zip(a.axes, a.bound))
    gm = [f"{SENSOR_WORD[a.sensor]} {axis} {name}" for a in both for axis, b in zip(a.axes, a.bound)
          for name in b.inflation if name.startswith("GM")]
    header = export_header(run_id, both, what="The OVERBOUNDING model for filters: its Allan deviation is at or above "
                                              "the "
                           "measured curve's upper confidence bound at every fitted tau.")
    header.append(f"Inflation over the best fit: {factors}.")
    if gm:
        header.append(f"Gauss-Markov terms of the overbound ({', '.join(gm)}) have no Kalibr field; model them as "
                      "extra states.")
    out[f"exports/{device}_imu_overbound.yaml"] = kalibr_imu_yaml(gyro.overbound_terms, accel.overbound_terms,
                                                                  update_rate, header=header, **kalibr)
    return out


def _matlab_export(run_id: str, device: str, analysis: SensorAllan, *, constant_bias: dict,
                   datasheet) -> tuple[str, str] | str:
    """MATLAB's ``<device>_gyroparams.m`` or ``_accelparams.m`` of a three-axis sensor as (path, text), or why not."""
    unresolved = [axis for axis, terms in zip(analysis.axes, analysis.selected) if not terms["N"].resolved]
    if unresolved:  # NoiseDensity has no upper-bound form in MATLAB's object: say so rather than write a guess
        name = "gyroparams" if analysis.sensor == "gyro" else "accelparams"
        reasons = "; ".join(f"{axis}: {analysis.selected[analysis.axes.index(axis)]['N'].reason}"
                            for axis in unresolved)
        return f"{device}_{name}.m: the white noise N is not resolved on axis {', '.join(unresolved)} ({reasons})"
    sensor = analysis.sensor
    resolution, where = _resolution_for(analysis, datasheet)
    header = export_header(run_id, [analysis], what=f"Resolution: {where}.")
    beyond = terms_beyond_params(analysis.axes, analysis.selected, [m.gauss_markov for m in analysis.model],
                                 unit=RATE_UNIT[sensor])
    if beyond:
        header.append(f"Not carried by {'gyroparams' if sensor == 'gyro' else 'accelparams'} (no such property): "
                      f"{'; '.join(beyond)}. Model them as extra states; chapter 5 simulates them.")
    bias = np.asarray(constant_bias[sensor], dtype=float)
    if sensor == "gyro":
        rng = None if datasheet is None else datasheet.gyro_range_deg_s
        params = matlab_gyroparams(analysis.selected, constant_bias_deg_s=bias, resolution_deg_s=resolution,
                                   range_deg_s=rng)
    else:
        gravity = np.where(np.abs(bias) == np.abs(bias).max(), np.sign(bias) * STANDARD_GRAVITY_M_S2, 0.0)
        rng = (None if datasheet is None or datasheet.accel_range_g is None
               else datasheet.accel_range_g * STANDARD_GRAVITY_M_S2)
        params = matlab_accelparams(analysis.selected, constant_bias_m_s2=bias - gravity, resolution_m_s2=resolution,
                                    range_m_s2=rng)
    name = "gyroparams" if sensor == "gyro" else "accelparams"
    return f"exports/{device}_{name}.m", matlab_params_script(params, kind=sensor, header=header)


def _resolution_for(analysis: SensorAllan, datasheet) -> tuple[float | None, str]:
    """(LSB in deg/s or m/s², where it came from): :func:`~imuchar_helpers.chapters.exports.export_resolution`."""
    return export_resolution(analysis.sensor, datasheet, [r.lsb for r in analysis.resolution])
