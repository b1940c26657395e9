"""Chapter 5's figures, each drawn from what :mod:`imuchar_helpers.chapters.model` computes and shown once.

Each ``show_*`` function builds a figure of :mod:`imuchar_helpers.plotting.allan`
or :mod:`imuchar_helpers.plotting.model` with the chapter's titles and displays it
(:func:`imuchar_helpers.plotting.common.show`); the tables and sentences beside
them are :mod:`imuchar_helpers.chapters.model_views`'.
"""

from __future__ import annotations

from collections.abc import Mapping

import pandas as pd

from imuchar_helpers.analysis.gyro_model import response_demo
from imuchar_helpers.chapters.model import DeviceModel
from imuchar_helpers.chapters.model_demos import TermDemo, dynamics_rates, with_simulink_dynamics
from imuchar_helpers.chapters.model_views import overlay_results
from imuchar_helpers.plotting.allan import plot_allan
from imuchar_helpers.plotting.common import show
from imuchar_helpers.plotting.model import plot_round_trip, plot_step_and_sine, plot_term_by_term


def show_overlay(model: DeviceModel, simulations: Mapping) -> None:
    """The device's measured Allan deviation with those of its simulations (``{source: Simulation}``) over it."""
    show(plot_allan(overlay_results(model, simulations), channel_names=model.axes,
                    title=f"{model.device}: the measured Allan deviation against the simulations"))


def show_round_trip(table: pd.DataFrame, estimator: str) -> None:
    """The round trip of one estimator: every term recovered against the term put in, with its 95 % bounds."""
    show(plot_round_trip(table, title=f"Round trip, {estimator} estimator: recovered against expected (95 % bounds)"))


def show_term_demo(demo: TermDemo) -> None:
    """The Allan curve of each model term alone, beside its IEEE 952 line."""
    show(plot_term_by_term(demo))


def show_dynamics(model: DeviceModel, fs_hz: float) -> None:
    """The step and sine response of the device's first parameter set with the Simulink block's default dynamics,
    at the chapter's rate ``fs_hz`` and at 20× the natural frequency (:func:`~.model_demos.dynamics_rates`).
    """
    dynamic = with_simulink_dynamics(model.params[model.sources[0]])
    for rate, sine_hz in dynamics_rates(dynamic, fs_hz):
        demo = response_demo(dynamic, rate, sine_hz=sine_hz)
        show(plot_step_and_sine(demo, title=f"{model.device} ({model.sources[0]} set, Simulink-default dynamics) "
                                            f"at {rate:.4g} Hz"))
