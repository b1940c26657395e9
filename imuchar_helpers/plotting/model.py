"""Figures for the gyro-model chapter: simulated records, deterministic responses, term demos and round trips.

The functions only draw; the numbers come from
:mod:`imuchar_helpers.analysis.gyro_model` (:class:`~imuchar_helpers.analysis.gyro_model.SimulatedGyro`,
:func:`~imuchar_helpers.analysis.gyro_model.response_demo`) and
:mod:`imuchar_helpers.chapters.model` (:class:`~imuchar_helpers.chapters.model.TermDemo`,
:func:`~imuchar_helpers.chapters.model.round_trip_table`).
"""

from __future__ import annotations

import math

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.ticker import NullFormatter

from imuchar_helpers.plotting.common import device_color, envelope, use_report_style
from imuchar_helpers.units import AXES

__all__ = ["plot_simulated_series", "plot_step_and_sine", "plot_term_by_term", "plot_round_trip"]

_TERM_COLORS = {
    "white noise (ARW)": "#1f77b4",
    "flicker (bias instability)": "#2ca02c",
    "rate random walk": "#d62728",
    "white noise + quantizer": "#8c564b",
    "full model": "black",
}


def _time_axis(time_s: np.ndarray):
    """Time in the unit that keeps the tick labels short (s, min or h)."""
    span = float(time_s[-1] - time_s[0]) if time_s.size else 0.0
    if span > 3 * 3600:
        return time_s / 3600.0, "time (h)"
    if span > 3 * 60:
        return time_s / 60.0, "time (min)"
    return time_s, "time (s)"


def plot_simulated_series(
    sim,
    *,
    device: str = "sim",
    title: str | None = None,
    max_points: int = 4000,
    reference_deg_s: float | None = None,
    reference_label: str = "reference",
):
    """Plot a simulated gyro record, one panel per axis.

    Long records are drawn as their min/max envelope (``plotting.common.envelope``),
    so every excursion stays visible; a line shows the running mean over the
    same bins, and each panel's legend gives the record mean and std.

    Parameters
    ----------
    sim : imuchar_helpers.analysis.gyro_model.SimulatedGyro
        The record (rates in deg/s).
    device : str
        Colour key for ``plotting.common.device_color`` (default "sim").
    title : str, optional
        Figure title; default names the sampling rate, length and seed.
    max_points : int
        Points per panel before the envelope is used.
    reference_deg_s : float, optional
        A level to mark on every panel, deg/s (e.g. a published reference's
        simulated mean, −0.045), drawn dashed and labelled ``reference_label``.
    reference_label : str
        Legend text for that level.

    Returns
    -------
    matplotlib.figure.Figure
    """
    use_report_style()
    fig, axes = plt.subplots(3, 1, sharex=True, figsize=(10, 7))
    color = device_color(device)
    t_all, t_label = _time_axis(np.asarray(sim.time_s))
    for i, (ax, axis) in enumerate(zip(axes, AXES)):
        values = np.asarray(sim.rate_deg_s[:, i])
        t, lo, hi = envelope(t_all, values, max_points)
        mean, std = float(values.mean()), float(values.std(ddof=1))
        label = f"{axis}: mean {mean:+.3g}, std {std:.3g} deg/s"
        if values.size > max_points:
            ax.fill_between(t, lo, hi, color=color, alpha=0.45, linewidth=0, label=f"{label} (min/max envelope)")
            # bin means over the same bins the envelope used
            edges = np.linspace(0, values.size, max(1, max_points // 2) + 1).astype(int)
            bin_mean = np.add.reduceat(values, edges[:-1]) / np.diff(edges)
            ax.plot(t, bin_mean, color="k", linewidth=0.8, label="bin mean")
        else:
            ax.plot(t, values, color=color, linewidth=0.7, label=label)
        ax.axhline(0.0, color="0.4", linewidth=0.6, linestyle=":")
        if reference_deg_s is not None:
            ax.axhline(reference_deg_s, color="k", linewidth=1.0, linestyle="--", label=f"{reference_label} "
                                                                                        f"({reference_deg_s:+.3g} "
                                                                                        "deg/s)")
        ax.set_ylabel(f"gyro {axis} (deg/s)")
        ax.legend(loc="upper right")
    axes[-1].set_xlabel(t_label)
    fig.suptitle(title or f"Simulated gyro, {sim.fs_hz:g} Hz, {sim.duration_s / 3600:.3g} h, seed {sim.seed}")
    return fig


def plot_step_and_sine(demo, *, title: str | None = None):
    """Plot the noise-free responses: dynamics, quantization and saturation.

    Four panels: (a) the step response at the samples against the
    continuous H(s) step; (b) a slow ramp over eight LSBs, showing the
    quantization staircase; (c) a sine at ``demo.sine_hz`` with |H| and arg H
    annotated; (d) a sine at 1.5× the range, clipped at ±range.

    Parameters
    ----------
    demo : imuchar_helpers.analysis.gyro_model.ResponseDemo
        From :func:`imuchar_helpers.analysis.gyro_model.response_demo`.
    title : str, optional
        Figure title.

    Returns
    -------
    matplotlib.figure.Figure
    """
    use_report_style()
    fig, ((ax_step, ax_ramp), (ax_sine, ax_clip)) = plt.subplots(2, 2, figsize=(11, 7.5))
    sim_color = device_color("sim")
    held = dict(where="post", color="0.45", linewidth=1.0)
    ms = 1e3  # the step and sine panels read better in ms

    ax_step.step(demo.step_time_s * ms, demo.step_input_deg_s, label="true rate (held)", **held)
    gain_text = "" if demo.scale_x == 1 else f"{demo.scale_x:g}·"
    ax_step.plot(demo.step_continuous_time_s * ms, demo.step_continuous_deg_s, color="k", linewidth=1.0,
                 label=f"continuous {gain_text}H(s) step")
    ax_step.plot(demo.step_time_s * ms, demo.step_output_deg_s, "o", color=sim_color, markersize=3.5,
                 label=f"model samples ({demo.discretization})")
    if demo.natural_frequency_hz is not None:
        dyn = f"fn = {demo.natural_frequency_hz:.3g} Hz, ζ = {demo.damping:.3g}"
    else:
        dyn = "no dynamics"
    ax_step.set_title(f"(a) step response, {dyn}, fs = {demo.fs_hz:g} Hz")
    ax_step.set_xlabel("time (ms)")
    ax_step.set_ylabel("rate (deg/s)")
    ax_step.legend(loc="lower right")

    lsb = demo.resolution_deg_s
    scale = 1.0 / lsb if lsb > 0 else 1.0
    unit = "LSB" if lsb > 0 else "deg/s"
    ax_ramp.plot(demo.ramp_time_s, demo.ramp_input_deg_s * scale, color="0.45", linewidth=1.0, label="true rate")
    ax_ramp.step(demo.ramp_time_s, demo.ramp_output_deg_s * scale, where="post", color=sim_color, linewidth=1.2,
                 label="model output")
    lsb_text = f"LSB = {lsb:.4g} deg/s" if lsb > 0 else "no quantizer"
    ax_ramp.set_title(f"(b) quantization, {lsb_text}")
    ax_ramp.set_xlabel("time (s)")
    ax_ramp.set_ylabel(f"rate ({unit})")
    ax_ramp.legend(loc="upper left")

    ax_sine.step(demo.sine_time_s * ms, demo.sine_input_deg_s, label="true rate (held)", **held)
    ax_sine.plot(demo.sine_continuous_time_s * ms, demo.sine_continuous_deg_s, color="k", linewidth=1.0,
                 label=f"continuous {gain_text}H(s) response")
    ax_sine.plot(demo.sine_time_s * ms, demo.sine_output_deg_s, "o", color=sim_color, markersize=2.5,
                 label="model samples")
    ax_sine.set_title(f"(c) sine {demo.sine_hz:.3g} Hz: |H| = {demo.sine_gain:.3f}, arg H = {demo.sine_phase_deg:.1f}°")
    ax_sine.set_xlabel("time (ms)")
    ax_sine.set_ylabel("rate (deg/s)")
    ax_sine.legend(loc="lower left", fontsize=8)

    ax_clip.plot(demo.clip_time_s, demo.clip_input_deg_s, color="0.45", linewidth=1.0, label="true rate")
    ax_clip.plot(demo.clip_time_s, demo.clip_output_deg_s, color=sim_color, linewidth=1.4, label="model output")
    if demo.range_deg_s is not None:
        for sign in (1, -1):
            ax_clip.axhline(sign * demo.range_deg_s, color="k", linewidth=0.7, linestyle="--")
        ax_clip.set_title(f"(d) saturation at ±{demo.range_deg_s:g} deg/s")
    else:
        ax_clip.set_title("(d) no saturation")
    ax_clip.set_xlabel("time (s)")
    ax_clip.set_ylabel("rate (deg/s)")
    ax_clip.legend(loc="lower left")
    if title:
        fig.suptitle(title)
    return fig


def plot_term_by_term(demo, *, title: str | None = None):
    """Allan deviation with one model term on at a time, each beside its IEEE 952 line.

    Parameters
    ----------
    demo : imuchar_helpers.chapters.model.TermDemo
        The curves (x axis, deg/s) and their theory lines.
    title : str, optional
        Figure title.

    Returns
    -------
    matplotlib.figure.Figure
    """
    use_report_style()
    fig, ax = plt.subplots(figsize=(9, 6.5), layout="constrained")
    for index, (label, result) in enumerate(demo.curves.items()):
        color = _TERM_COLORS.get(label, f"C{index}")
        ax.fill_between(result.tau_s, result.lower, result.upper, color=color, alpha=0.15, linewidth=0)
        ax.loglog(result.tau_s, result.adev, color=color, marker=".", markersize=4,
                  linewidth=2.0 if label == "full model" else 1.4, label=label)
        if label in demo.theory:
            ax.loglog(demo.tau_s, demo.theory[label], color=color, linestyle="--", linewidth=1.0)
    lows = [float(np.min(r.lower[r.lower > 0])) for r in demo.curves.values()]
    highs = [float(np.max(r.upper)) for r in demo.curves.values()]
    ax.set_ylim(min(lows) / 1.5, max(highs) * 1.5)
    ax.set_xlabel("τ (s)")
    ax.set_ylabel("σ(τ) (deg/s)")
    ax.grid(True, which="both", alpha=0.25)
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch

    handles, labels = ax.get_legend_handles_labels()
    handles += [Line2D([], [], color="0.3", linestyle="--", linewidth=1.0), Patch(color="0.5", alpha=0.3, linewidth=0)]
    labels += ["IEEE 952 line of the same colour", "Allan confidence band"]
    fig.legend(handles, labels, loc="outside lower center", ncol=4, fontsize=8)
    ax.set_title(title or f"{demo.device}: each term alone (x axis), simulated (solid) and theory (dashed)")
    return fig


_PASS, _FAIL = "#1a7f37", "#b00020"


def _term_label(r) -> str:
    return f"{r.device} {r.source} {r.axis} {r.term}"


def _draw_present(ax_in, present) -> None:
    """The round trip's left panel: each term put in, as its deviation from the expected value, in percent."""
    green, red = _PASS, _FAIL
    for i, row in enumerate(present.to_dict("records")):
        color = green if row["pass"] else red
        scale = 100.0 / row["expected"]
        if np.isnan(row["recovered"]):
            upper = (row["upper"] - row["expected"]) * scale if not np.isnan(row["upper"]) else np.nan
            ax_in.plot([-100.0, upper], [i, i], color=color, linestyle="--", linewidth=1.2)
            ax_in.plot([upper], [i], marker="<", color=color, markersize=7)
        else:
            value = (row["recovered"] - row["expected"]) * scale
            err = [[value - (row["lower"] - row["expected"]) * scale],
                   [(row["upper"] - row["expected"]) * scale - value]]
            ax_in.errorbar([value], [i], xerr=err, fmt="o", color=color, markersize=5, capsize=3)
    ax_in.axvline(0.0, color="k", linewidth=0.8)
    ax_in.set_yticks(range(len(present)))
    ax_in.set_yticklabels([_term_label(r) for r in present.itertuples()], fontsize=8)
    ax_in.invert_yaxis()
    relative = present[["lower", "upper"]].sub(present["expected"], axis=0).div(present["expected"], axis=0)
    span = relative.abs().max().max()
    limit = 100.0 * (span if np.isfinite(span) else 0.1) * 1.3
    ax_in.set_xlim(-limit, limit)
    ax_in.set_xlabel("recovered − expected (% of expected), with the bounds")
    ax_in.set_title("terms put in")


def plot_round_trip(table, *, title: str | None = None):
    """Recovered noise terms against the values put in, with their bounds.

    Left: terms put in, as the recovered value's deviation from the expected
    one, in percent, with its bounds (green: the expected value is inside,
    red: outside; a dashed bar ending in ◁ is a term not resolved, drawn up to
    its upper bound). Right: terms left out of the model (0), as the upper
    bound the estimator gives (log scale; a solid marker means the term was
    wrongly detected).

    Parameters
    ----------
    table : pandas.DataFrame
        From :func:`imuchar_helpers.chapters.model.round_trip_table` (one or
        more concatenated).
    title : str, optional
        Figure title.

    Returns
    -------
    matplotlib.figure.Figure
    """
    use_report_style()
    present = table[table["expected"] > 0].reset_index(drop=True)
    absent = table[table["expected"] == 0].reset_index(drop=True)
    height = 1.2 + 0.28 * max(len(present), len(absent), 4)
    fig, (ax_in, ax_out) = plt.subplots(1, 2, figsize=(12, height), gridspec_kw={"width_ratios": [3, 2]},
                                        layout="constrained")
    green, red = _PASS, _FAIL
    _draw_present(ax_in, present)

    for i, row in enumerate(absent.to_dict("records")):
        detected = not np.isnan(row["recovered"])
        color = red if not row["pass"] else green
        if detected:
            ax_out.errorbar([row["recovered"]], [i], xerr=[[row["recovered"] - row["lower"]],
                                                           [row["upper"] - row["recovered"]]],
                            fmt="o", color=color, markersize=5, capsize=3)
        elif not np.isnan(row["upper"]):
            ax_out.plot([row["upper"]], [i], marker="<", color=color, markersize=7, linestyle="none")
    ax_out.set_xscale("log")
    shown = absent[["recovered", "lower", "upper"]].to_numpy(dtype=float)
    shown = shown[np.isfinite(shown) & (shown > 0)]
    if shown.size:
        # at least a decade, with only the decade ticks labelled, so a narrow range stays readable
        low, high = float(shown.min()) / 2.0, float(shown.max()) * 2.0
        centre = math.sqrt(low * high)
        ax_out.set_xlim(min(low, centre / math.sqrt(10.0)), max(high, centre * math.sqrt(10.0)))
    ax_out.xaxis.set_minor_formatter(NullFormatter())
    ax_out.set_yticks(range(len(absent)))
    ax_out.set_yticklabels([f"{_term_label(r)} ({r.unit})" for r in absent.itertuples()], fontsize=8)
    ax_out.invert_yaxis()
    ax_out.set_xlabel("upper bound of a term left out (its unit)")
    ax_out.set_title("terms left out (0): how large they could be")
    from matplotlib.lines import Line2D

    handles = [Line2D([], [], marker="o", color=green, linestyle="none"),
               Line2D([], [], marker="o", color=red, linestyle="none"),
               Line2D([], [], marker="<", color="0.3", linestyle="--")]
    fig.legend(handles, ["expected value inside the bounds (pass)", "outside (fail)", "not resolved: upper bound"],
               loc="outside lower center", ncol=3, fontsize=8)
    fig.suptitle(title or "Round trip: noise terms recovered from the simulations")
    return fig
