"""The gyro model's measured set from a run's metrics: the published model's terms as :class:`GyroParams`.

The model chapter (:mod:`imuchar_helpers.chapters.model`) simulates the model the Allan chapter published. This
module reads it from the metrics contract (:mod:`imuchar_helpers.metrics`) and hands plain values to
:meth:`GyroParams.measured <imuchar_helpers.analysis.gyro_model.GyroParams.measured>`, so the analysis layer never
sees the report's file format.
"""

from __future__ import annotations

import math
from collections.abc import Mapping

from imuchar_helpers.analysis.gyro_model import GyroParams
from imuchar_helpers.errors import ImucharError
from imuchar_helpers.metrics import AxisMetrics, RunMetrics
from imuchar_helpers.units import AXES

__all__ = ["GM_UNITS", "MEASURED_TERMS", "OPTIONAL_TERMS", "gyro_params_from_metrics"]

#: Units a Gauss-Markov σ may carry in metrics, and their factor to deg/s.
GM_UNITS = {"deg/s": 1.0, "rad/s": 180.0 / math.pi, "deg/h": 1.0 / 3600.0}
#: The terms every axis must carry (value float or null).
MEASURED_TERMS = ("arw_deg_rt_hr", "bias_instability_deg_hr", "rrw_deg_hr_rt_hr")
#: Terms of the selected model a metrics file of an older chapter may lack (off where absent).
OPTIONAL_TERMS = ("quantization_deg", "rate_ramp_deg_hr2")


def gyro_params_from_metrics(metrics: RunMetrics | Mapping, device: str, *,
                             base: GyroParams | None = None) -> GyroParams:
    """Parameters measured by the project, read from a run's metrics.

    Reads ``devices.<device>.gyro.<axis>`` for axis x, y, z (see
    :mod:`imuchar_helpers.metrics`): the bias (becomes the constant bias),
    the terms ``arw_deg_rt_hr``, ``bias_instability_deg_hr``,
    ``rrw_deg_hr_rt_hr`` and, where written, ``quantization_deg`` and
    ``rate_ramp_deg_hr2``, and the Gauss-Markov processes of
    ``noise_model.gauss_markov`` (σ and τc): every term of the published
    model. An unresolved term (value None) switches that term off on that
    axis; its ``reason`` is kept in :attr:`GyroParams.notes`.

    Parameters
    ----------
    metrics : RunMetrics or mapping
        The run's metrics (:func:`imuchar_helpers.metrics.read_metrics`), or
        a dict in that format (validated against the schema).
    device : str
        Device id, e.g. ``"imu"``.
    base : GyroParams, optional
        Supplies what measurements do not: scale/cross coupling,
        g-sensitivity, dynamics, range, resolution, temperature terms
        (e.g. ``GyroParams.from_datasheet(...)``). Default: none of them.

    Raises
    ------
    ImucharError
        When the device, an axis, its bias or a term is missing, or a Gauss-Markov process lacks σ, τc or a
        known unit: one line naming the key.
    """
    where = f"metrics['devices'][{device!r}]['gyro']"
    run = metrics if isinstance(metrics, RunMetrics) else RunMetrics.excerpt(metrics)
    gyro = run.sensor(device, "gyro")
    values: dict[str, list[float]] = {name: [] for name in ("constant_bias_deg_s", *MEASURED_TERMS, *OPTIONAL_TERMS)}
    processes = []
    notes = [f"measured values from {where}"]
    for axis in AXES:
        if axis not in gyro:
            raise ImucharError(f"{where} has no axis '{axis}'; every axis x, y, z is needed")
        entry = gyro[axis]
        if entry.bias is None:
            raise ImucharError(f"{where}['{axis}'] has no bias_deg_s; run the static chapter (01) first")
        values["constant_bias_deg_s"].append(float(entry.bias))
        for term, value in _axis_terms(entry, axis, f"{where}['{axis}']", notes).items():
            values[term].append(value)
        processes.append(_processes(entry, f"{where}['{axis}']"))
    return GyroParams.measured(**{name: tuple(v) for name, v in values.items()}, gauss_markov=tuple(processes),
                               notes=notes, base=base)


def _axis_terms(entry: AxisMetrics, axis: str, where: str, notes: list) -> dict[str, float]:
    """The noise terms of one axis (0 where off), the reason of each unresolved one appended to ``notes``."""
    out = {}
    for term in MEASURED_TERMS:
        metric = entry.term(term)
        if metric is None:
            raise ImucharError(f"{where} has no '{term}'; it must be an object with a 'value' (float or null)")
        out[term] = 0.0 if metric.value is None else float(metric.value)
        if metric.value is None:
            notes.append(f"{axis} {term} off: {metric.reason or 'no value measured (no reason given)'}")
    for term in OPTIONAL_TERMS:
        metric = entry.term(term)
        out[term] = 0.0 if metric is None or metric.value is None else float(metric.value)
    return out


def _processes(entry: AxisMetrics, where: str) -> tuple:
    """The (σ deg/s, τc s) pairs of an axis's ``noise_model.gauss_markov`` (none without a noise model)."""
    model = entry.noise_model
    if model is None:
        return ()
    out = []
    for k, gm in enumerate(model.gauss_markov, start=1):
        unit = "deg/s" if gm.unit is None else gm.unit
        if unit not in GM_UNITS or gm.sigma is None or gm.tau_c_s is None:
            raise ImucharError(f"{where}['noise_model']['gauss_markov'][{k - 1}] needs sigma, tau_c_s and a unit among "
                               f"{', '.join(GM_UNITS)}; got {gm.to_json()!r}; rebuild chapter 02 of this run")
        out.append((float(gm.sigma) * GM_UNITS[unit], float(gm.tau_c_s)))
    return tuple(out)
