"""Chapter 5's whole analysis: the models, simulations and round trips of every chosen device, and its metrics."""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from imuchar_helpers.analysis.gyro_model import GyroParams
from imuchar_helpers.chapters.model.measured import device_models
from imuchar_helpers.chapters.model.settings import ESTIMATORS, ChapterSettings
from imuchar_helpers.chapters.model.simulation import (
    published_agreement,
    round_trip_metrics,
    round_trip_table,
    simulate_sources,
)


def gyroparams_equivalent(params: GyroParams) -> dict:
    """The same model in MATLAB ``gyroparams`` properties and units (3-element lists per axis).

    ``NoiseDensity`` (rad/s)/√Hz = N, ``BiasInstability`` rad/s = B,
    ``RandomWalk`` (rad/s)·√Hz = K, ``ConstantBias`` rad/s,
    ``MeasurementRange`` rad/s (Inf: none), ``Resolution`` (rad/s)/LSB,
    ``AxesMisalignment`` % (3×3, 100 on the diagonal for unit gain). The
    Aerospace Blockset block's second-order dynamics and g-sensitive bias have
    no ``gyroparams`` property; ``AccelerationBias`` is the g-sensitivity's
    diagonal in (rad/s)/(m/s²).
    """
    to_rad = math.pi / 180.0
    return {
        "NoiseDensity": [float(v) * to_rad for v in params.noise_density_deg_rt_s],
        "BiasInstability": [float(v) * to_rad for v in params.bias_instability_deg_s],
        "RandomWalk": [float(v) * to_rad for v in params.rrw_deg_s_rt_s],
        "ConstantBias": [float(v) * to_rad for v in params.constant_bias_deg_s],
        "MeasurementRange": math.inf if params.range_deg_s is None else params.range_deg_s * to_rad,
        "Resolution": params.resolution_deg_s * to_rad,
        "AxesMisalignment": (100.0 * np.asarray(params.scale_cross)).tolist(),
        "AccelerationBias": [float(np.asarray(params.g_sensitivity_deg_s_per_m_s2)[i, i]) * to_rad for i in range(3)],
    }


@dataclass(frozen=True, eq=False)
class ModelAnalysis:
    """Chapter 5's models, simulations and round trips; its tables and sentences are views of it.

    Attributes
    ----------
    settings : ChapterSettings
        The resolved parameters.
    allan_metrics : dict or None
        The Allan chapter's metrics the measured sets came from (None: measured here).
    models : tuple of DeviceModel
        One per simulated device.
    simulations : mapping
        Device -> source -> :class:`Simulation`.
    round_trips : mapping
        Estimator -> :func:`round_trip_table` over every simulation.
    """

    settings: ChapterSettings
    allan_metrics: Mapping | None
    models: tuple
    simulations: Mapping
    round_trips: Mapping

    def metrics(self) -> dict:
        """The ``model`` metrics (:func:`round_trip_metrics` with the chosen estimator), and per device
        ``published_agreement``: the measured simulation against the published model's Allan deviation, per axis.
        """
        out = round_trip_metrics(self.models, self.simulations, self.settings.estimator)
        for row in published_agreement(self.models, self.simulations):
            entry = {k: v for k, v in row.items() if k not in ("device", "axis")}
            out[row["device"]].setdefault("published_agreement", {})[row["axis"]] = entry
        return {"model": out}


def analyse_model(ctx, settings: ChapterSettings, allan_metrics: Mapping | None) -> ModelAnalysis:
    """Build both parameter sets of every chosen device, simulate them, and recover every term with both estimators."""
    models = tuple(device_models(ctx, settings, allan_metrics))
    simulations = {model.device: simulate_sources(model, settings) for model in models}
    every = [sim for sims in simulations.values() for sim in sims.values()]
    round_trips = {name: round_trip_table(every, estimator=name) for name in ESTIMATORS}
    return ModelAnalysis(settings, allan_metrics, models, simulations, round_trips)

