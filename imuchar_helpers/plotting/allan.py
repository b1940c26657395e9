"""Allan-deviation figures, with confidence bounds and read-off lines.

Layout choice: one panel per sensor axis, devices overlaid, with a shared
y scale. The review question is "which IMU is quieter, on which axis, in
which τ region": overlaying the devices on one panel answers it without
reading across panels, and the shared scale keeps axis-to-axis comparisons
honest (an outlier axis shows at a glance).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence

import numpy as np
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Patch

from imuchar_helpers.analysis.allan import AllanResult
from imuchar_helpers.analysis.noise_terms import (
    BIAS_INSTABILITY_FACTOR,
    model_adev,
    report_term,
    sensor_kind,
    term_adev,
)
from imuchar_helpers.errors import ImucharError
from imuchar_helpers.plotting.common import device_color, use_report_style
from imuchar_helpers.terms import TermSet

#: Slope labels and read-off τ (None: read at the minimum) of the lines drawn.
_LINE_STYLE = {
    "Q": ("−1", math.sqrt(3.0), "s"),
    "N": ("−½", 1.0, "v"),
    "B": ("0", None, "o"),
    "K": ("+½", 3.0, "^"),
    "R": ("+1", math.sqrt(2.0), "D"),
}
_TERM_COLORS = {"Q": "#8c564b", "N": "#1f77b4", "B": "#2ca02c", "K": "#d62728", "R": "#9467bd"}
_GYRO_NAMES = {"Q": "quantization", "N": "ARW", "B": "bias instability", "K": "RRW", "R": "rate ramp"}
_ACCEL_NAMES = {"Q": "quantization", "N": "VRW", "B": "bias instability", "K": "accel. random walk", "R": "ramp"}


def _data_ylim(results) -> tuple[float, float]:
    """Y range of the measured curves and bands (lines beyond it are clipped, not allowed to squash the data)."""
    low = min(float(np.min(r.lower[r.lower > 0])) for r in results)
    high = max(float(np.max(r.upper)) for r in results)
    return low / 2.0, high * 1.6


def _terms_for_channel(terms, channel: int, n_channels: int):
    if terms is None:
        return None
    if isinstance(terms, TermSet):
        return terms if n_channels == 1 or channel == 0 else None
    if isinstance(terms, Mapping):
        values = list(terms.values())
    elif isinstance(terms, Sequence):
        values = list(terms)
    else:
        raise ImucharError(f"plot_allan: terms must be a TermSet or one per channel, got {type(terms).__name__}")
    return values[channel] if channel < len(values) else None


def _read_point(terms: TermSet, symbol: str, result: AllanResult):
    """(τ, σ) where the term is read off: τ = 1 s (N), 3 s (K), √3 s (Q), √2 s (R), the floor's τ (B)."""
    term = terms[symbol]
    label, tau_read, _ = _LINE_STYLE[symbol]
    if symbol == "B":
        tau_read = term.tau_s if term.tau_s is not None else float(result.tau_s[np.argmin(result.adev)])
        return tau_read, BIAS_INSTABILITY_FACTOR * float(term.value)
    return tau_read, float(term.value)


def _draw_terms(ax, result: AllanResult, terms: TermSet, color: str, *, label_lines: bool) -> None:
    tau = np.geomspace(result.tau_s[0], result.tau_s[-1], 200)
    for symbol in ("Q", "N", "B", "K", "R"):
        term = terms[symbol]
        if not term.resolved:
            continue
        slope_label, _, marker = _LINE_STYLE[symbol]
        line = term_adev(terms, symbol, tau)
        ax.plot(tau, line, ls="--", lw=1.0, color=color, alpha=0.8)
        tau_read, sigma_read = _read_point(terms, symbol, result)
        ax.plot([tau_read], [sigma_read], marker=marker, ms=7, mfc="white", mec=color, mew=1.5, ls="none", zorder=5)
        if term.tau_s is not None and symbol != "B":
            # where the slope line touches the curve (the point it was drawn through)
            i = int(np.argmin(np.abs(result.tau_s - term.tau_s)))
            ax.plot([result.tau_s[i]], [result.adev[i]], marker=marker, ms=5, color=color, ls="none", zorder=5)
        if label_lines:
            # Falling lines are labelled near the short-τ end, the others near the long-τ end, inside the axes.
            at = {"Q": 0.04, "N": 0.08, "B": 0.93, "K": 0.85, "R": 0.93}[symbol]
            k = int(at * (tau.size - 1))
            ax.annotate(
                f"{slope_label} ({symbol})",
                (tau[k], line[k]),
                textcoords="offset points",
                xytext=(0, 5),
                ha="right" if at > 0.5 else "left",
                fontsize=8,
                color=color,
            )


def plot_allan(
    results_by_device: Mapping,
    *,
    channel_names=("x", "y", "z"),
    terms_by_device: Mapping | None = None,
    unit: str = "deg/s",
    title: str = "",
) -> Figure:
    """Log-log Allan deviation per axis, devices overlaid, with confidence bands and read-off lines.

    Parameters
    ----------
    results_by_device : mapping of str to AllanResult
        One (possibly multi-channel) result per device, channels in
        ``channel_names`` order.
    channel_names : sequence of str
        Names of the channels, one panel each.
    terms_by_device : mapping of str to (TermSet or sequence of TermSet), optional
        Noise terms per device and channel. Resolved terms are drawn as dashed
        lines of slope −½ (N), 0 (B), +½ (K) (and −1, +1 for Q, R) with their
        read-off points marked: τ = 1 s for N, the minimum for B, τ = 3 s for K.
    unit : str
        Unit of σ(τ) for the y label.
    title : str
        Figure title.

    Returns
    -------
    matplotlib.figure.Figure
    """
    if not results_by_device:
        raise ImucharError("plot_allan: no results given")
    for device, result in results_by_device.items():
        if not isinstance(result, AllanResult):
            raise ImucharError(f"plot_allan: {device!r} maps to a {type(result).__name__}, not an AllanResult")
    use_report_style()
    n_panels = min(len(channel_names), max(r.n_channels for r in results_by_device.values()))
    n_panels = max(n_panels, 1)
    # one or two panels: wide enough for the legend's columns and the title (they would be cut at the edges)
    fig = Figure(figsize=(max(4.4 * n_panels + 0.6, 8.0), 5.0), layout="constrained")
    axes = np.atleast_1d(fig.subplots(1, n_panels, sharex=True, sharey=True, squeeze=False)[0])
    confidence = next(iter(results_by_device.values())).confidence
    for panel, ax in enumerate(axes):
        _draw_allan_panel(ax, panel, results_by_device, terms_by_device)
        ax.set_title(f"{channel_names[panel]} axis")
        ax.set_xlabel("τ [s]")
        ax.grid(True, which="both", alpha=0.25)
    axes[0].set_ylabel(f"σ(τ) [{unit}]")
    axes[0].set_ylim(*_allan_ylim(results_by_device, terms_by_device, n_panels))
    handles, labels = axes[0].get_legend_handles_labels()
    _add_allan_legend(fig, handles, labels, confidence, bool(terms_by_device), n_panels)
    if title:
        fig.suptitle(title)
    return fig


def _draw_allan_panel(ax, panel: int, results_by_device: Mapping, terms_by_device: Mapping | None) -> None:
    """One axis's panel of :func:`plot_allan`: each device's curve and band, and its terms' lines."""
    for index, (device, result) in enumerate(results_by_device.items()):
        if panel >= result.n_channels:
            continue
        one = result.channel(panel)
        color = device_color(device, index)
        ax.fill_between(one.tau_s, one.lower, one.upper, color=color, alpha=0.18, lw=0)
        ax.loglog(one.tau_s, one.adev, color=color, lw=1.6, marker=".", ms=3, label=device)
        if terms_by_device and device in terms_by_device:
            terms = _terms_for_channel(terms_by_device[device], panel, result.n_channels)
            if terms is not None:
                _draw_terms(ax, one, terms, color, label_lines=index == 0)


def _allan_ylim(results_by_device: Mapping, terms_by_device: Mapping | None, n_panels: int) -> tuple[float, float]:
    """The y range of :func:`plot_allan`: the data's, extended down to the read-off points within reason."""
    low, high = _data_ylim(results_by_device.values())
    # Keep read-off points in view (K at 3 s often lies far below the curve), within reason.
    if terms_by_device:
        read_points = [
            _read_point(terms, symbol, results_by_device[device].channel(panel))[1]
            for device, per_channel in terms_by_device.items() if device in results_by_device
            for panel in range(n_panels)
            for terms in [_terms_for_channel(per_channel, panel, results_by_device[device].n_channels)]
            if terms is not None
            for symbol in ("N", "B", "K") if terms[symbol].resolved
        ]
        if read_points:
            low = max(min(low, 0.7 * min(read_points)), low / 20.0)
    return low, high


def _add_allan_legend(fig, handles: list, labels: list, confidence: float, with_terms: bool, n_panels: int) -> None:
    """The legend of :func:`plot_allan` below its panels (the band, and the terms' lines and markers)."""
    handles.append(Patch(color="0.6", alpha=0.35, lw=0))
    labels.append(f"{100 * confidence:.0f}% confidence band")
    if with_terms:
        handles.append(Line2D([], [], ls="--", color="0.3"))
        labels.append("fitted −½ / 0 / +½ lines")
        for symbol, text in (("N", "N read at τ = 1 s"), ("B", "B at the minimum"), ("K", "K read at τ = 3 s")):
            handles.append(Line2D([], [], marker=_LINE_STYLE[symbol][2], mfc="white", mec="0.3", ls="none"))
            labels.append(text)
        handles.append(Line2D([], [], marker="v", color="0.3", ms=5, ls="none"))
        labels.append("point a slope line is drawn through")
    # Below the panels: a legend inside would hide part of some curve.
    fig.legend(handles, labels, loc="outside lower center", ncol=min(len(labels), 3 if n_panels == 1 else 5),
               fontsize=8, frameon=False)


def plot_term_contributions(
    result: AllanResult,
    terms: TermSet,
    *,
    channel=None,
    unit: str = "deg/s",
    title: str = "",
) -> Figure:
    """One channel's ADEV beside each noise term's own σ(τ) and their sum (the model).

    Parameters
    ----------
    result : AllanResult
        The measured Allan deviation.
    terms : TermSet
        Terms of that channel (from :func:`~imuchar_helpers.analysis.noise_terms.fit_noise_model`
        or :func:`~imuchar_helpers.analysis.noise_terms.slope_method`). For a fit, every
        fitted coefficient is drawn (dotted if not resolved); for the slope
        method, the resolved ones.
    channel : int, optional
        Column of a multi-channel result.
    unit : str
        Unit of σ(τ) for the y label.
    title : str
        Figure title.

    Returns
    -------
    matplotlib.figure.Figure
    """
    if not isinstance(result, AllanResult):
        raise ImucharError(f"plot_term_contributions: expected an AllanResult, got {type(result).__name__}")
    if result.n_channels > 1 and channel is None:
        raise ImucharError(f"plot_term_contributions: the result has {result.n_channels} channels; pass channel=")
    one = result.channel(0 if channel is None else int(channel))
    use_report_style()
    fig = Figure(figsize=(7.5, 5.0), layout="constrained")
    ax = fig.subplots()
    ax.fill_between(one.tau_s, one.lower, one.upper, color="0.5", alpha=0.25, lw=0,
                    label=f"{100 * one.confidence:.0f}% confidence band")
    ax.loglog(one.tau_s, one.adev, color="black", lw=1.8, marker=".", ms=3, label="measured σ(τ)")
    analysed_low, analysed_high = terms.tau_range_s or (float("nan"), float("nan"))
    if np.isfinite(analysed_low) and analysed_low > one.tau_s[0]:
        ax.axvspan(one.tau_s[0], analysed_low, color="0.85", alpha=0.5, lw=0, label="τ left out of the analysis")
    if np.isfinite(analysed_high) and analysed_high < one.tau_s[-1]:
        ax.axvspan(analysed_high, one.tau_s[-1], color="0.85", alpha=0.5, lw=0)
    tau = np.geomspace(one.tau_s[0], one.tau_s[-1], 300)
    for symbol in ("Q", "N", "B", "K", "R"):
        raw = terms[symbol]
        fitted = terms.fitted is not None and terms.fitted.get(symbol, 0.0) > 0
        if not (raw.resolved or fitted):
            continue
        line = term_adev(terms, symbol, tau)
        _, shown = report_term(terms, symbol)
        pretty = (_GYRO_NAMES if sensor_kind(terms) == "gyro" else _ACCEL_NAMES)[symbol]
        if raw.resolved:
            text = f"{symbol} ({_LINE_STYLE[symbol][0]}): {pretty} {shown.value:.4g}"
            if shown.lower is not None and shown.upper is not None:
                text += f" [{shown.lower:.3g}, {shown.upper:.3g}]"
            text += f" {shown.unit}"
            ax.loglog(tau, line, ls="--", lw=1.4, color=_TERM_COLORS[symbol], label=text)
        else:
            ax.loglog(tau, line, ls=":", lw=1.2, color=_TERM_COLORS[symbol], label=f"{symbol}: fitted, not resolved")
    ax.loglog(tau, model_adev(terms, tau), color="#ff7f0e", lw=1.2, label="model: sum of the terms")
    ax.set_xlabel("τ [s]")
    ax.set_ylabel(f"σ(τ) [{unit}]")
    low, high = _data_ylim([one])
    ax.set_ylim(low / 5.0, high)  # room below the curve for the terms it is made of
    ax.grid(True, which="both", alpha=0.25)
    ax.legend(loc="lower left", fontsize=8)
    ax.set_title(title or f"IEEE 952 terms ({terms.method}) against the measured curve")
    return fig



_COMPONENT_STYLE = {"Q": ("#8c564b", "−1"), "N": ("#1f77b4", "−½"), "B": ("#2ca02c", "0"), "K": ("#d62728", "+½"),
                    "R": ("#9467bd", "+1")}
_GM_COLORS = ("#e377c2", "#17becf", "#bcbd22")


def _component_label(name: str, kind: str) -> str:
    if name.startswith("GM"):
        return f"{name}: Gauss-Markov (bump)"
    names = _GYRO_NAMES if kind == "gyro" else _ACCEL_NAMES
    return f"{name} ({_COMPONENT_STYLE[name][1]}): {names[name]}"


def _residual_taus(one: AllanResult, model) -> np.ndarray:
    """τ of the model's normalised residuals: the fitted range of the curve (the whole curve if the lengths say so)."""
    residuals = np.asarray(model.fit_quality.normalised_residuals, dtype=float)
    low, high = model.tau_range_s
    inside = one.tau_s[(one.tau_s >= low * (1 - 1e-9)) & (one.tau_s <= high * (1 + 1e-9))]
    if inside.size == residuals.size:
        return inside
    if one.tau_s.size == residuals.size:
        return one.tau_s
    raise ImucharError(f"plot_noise_model: {residuals.size} residuals for {inside.size} fitted τ points; pass the "
                       "model fitted to this curve")


def plot_noise_model(
    results: Sequence,
    models: Sequence,
    bounds: Sequence,
    *,
    axes: Sequence[str],
    kind: str = "gyro",
    unit: str = "deg/s",
    title: str = "",
    resolved: Sequence | None = None,
) -> Figure:
    """The selected noise model against the measured Allan deviation, per axis, with its residuals.

    Top row, one panel per axis: the measured σ(τ) with its confidence band,
    the selected model, each of its components (IEEE 952 terms and
    Gauss-Markov processes; the quantization line only where the model
    resolves Q) and the overbounding model for filters. Bottom row: the
    normalised residual of every fitted point as the model's fit quality
    gives it (a standard-normal score of the measured σ² under the model and
    the point's EDF), with the ±1σ band; τ ranges where the data leave the
    model are shaded in both rows.

    Parameters
    ----------
    results : sequence of AllanResult
        One 1-D result per axis.
    models : sequence
        The selected model per axis (``fit_selected_model``): ``terms``,
        ``components(τ)``, ``adev(τ)``, ``fit_quality``, ``tau_range_s``.
    bounds : sequence
        The overbound per axis (``overbound``), with ``adev(τ)``.
    axes : sequence of str
        Axis names, one panel column each.
    kind : {"gyro", "accel"}
        Names the terms (ARW or VRW, ...).
    unit : str
        Unit of σ(τ).
    title : str
        Figure title.
    resolved : sequence of sets of str, optional
        Per axis, the IEEE 952 symbols reported as resolved; only their lines
        are drawn (default: every term of the model).

    Returns
    -------
    matplotlib.figure.Figure
    """
    if not (len(results) == len(models) == len(bounds) == len(axes)) or not axes:
        raise ImucharError("plot_noise_model: give one result, model, overbound and axis name per axis")
    use_report_style()
    n = len(axes)
    fig = Figure(figsize=(max(4.6 * n + 0.8, 8.0), 6.6), layout="constrained")
    grid = fig.subplots(2, n, sharex="col", squeeze=False, gridspec_kw={"height_ratios": [3.0, 1.25]})
    top, bottom = grid[0], grid[1]
    confidence = results[0].confidence
    seen: dict[str, object] = {}
    lows, highs = [], []
    for k, (one, model, bound) in enumerate(zip(results, models, bounds)):
        if not isinstance(one, AllanResult):
            raise ImucharError(f"plot_noise_model: axis {axes[k]} is a {type(one).__name__}, not an AllanResult")
        ax, rax = top[k], bottom[k]
        lows.append(float(np.min(one.lower[one.lower > 0])))
        highs.append(float(np.max(one.upper)))
        _draw_model_curves(ax, one, model, bound, kind, None if resolved is None else resolved[k])
        _draw_model_residuals(ax, rax, one, model)
        ax.set_title(f"{axes[k]} axis: {'fits' if model.fit_quality.adequate else 'does NOT fit'} "
                     f"(p = {model.fit_quality.p_value:.2g})", fontsize=10)
        rax.set_xlabel("τ [s]")
        for a in (ax, rax):
            a.grid(True, which="both", alpha=0.25)
        for handle, label in zip(*ax.get_legend_handles_labels()):
            seen.setdefault(label, handle)
        for handle, label in zip(*rax.get_legend_handles_labels()):
            seen.setdefault(label, handle)
    low, high = min(lows) / 4.0, max(highs) * 1.6
    for ax in top:
        ax.set_ylim(low, high)
    for ax in top[1:]:
        ax.sharey(top[0])
    top[0].set_ylabel(f"σ(τ) [{unit}]")
    bottom[0].set_ylabel("normalised residual [σ]")
    seen[f"{100 * confidence:.0f}% confidence band"] = Patch(color="0.55", alpha=0.3, lw=0)
    fig.legend(list(seen.values()), list(seen.keys()), loc="outside lower center", ncol=3 if n == 1 else 4, fontsize=8,
               frameon=False)
    if title:
        fig.suptitle(title)
    return fig


def _draw_model_curves(ax, one: AllanResult, model, bound, kind: str, resolved) -> None:
    """An axis's top panel of :func:`plot_noise_model`: the curve, the model's components, the model and overbound.

    ``resolved`` is the axis's set of IEEE 952 symbols whose lines are drawn (None: every term of the model).
    """
    tau = np.geomspace(one.tau_s[0], one.tau_s[-1], 300)
    fitted = (tau >= model.tau_range_s[0]) & (tau <= model.tau_range_s[1])
    ax.fill_between(one.tau_s, one.lower, one.upper, color="0.55", alpha=0.3, lw=0)
    ax.loglog(one.tau_s, one.adev, color="black", lw=1.6, marker=".", ms=3, label="measured σ(τ)")
    lines = tuple(getattr(model, "lines", ()))
    for name, curve in model.components(tau).items():
        if name.startswith("SIN"):
            line = lines[int(name[3:]) - 1]
            ax.loglog(tau, curve, ls=":", lw=1.3, color="#8c564b",
                      label=f"periodic line {line.freq_hz:.3g} Hz (not noise)")
            continue
        if not name.startswith("GM"):
            term = model.terms.get(name)
            if term is None or term.value is None or (resolved is not None and name not in resolved):
                continue  # a Q (or any) line is drawn only where the model resolves it
            color = _COMPONENT_STYLE[name][0]
        else:
            color = _GM_COLORS[(int(name[2:]) - 1) % len(_GM_COLORS) if name[2:].isdigit() else 0]
        ax.loglog(tau, curve, ls="--", lw=1.2, color=color, label=_component_label(name, kind))
    white_only = str(getattr(model, "selected_by", "")).startswith("short record")
    ax.loglog(tau[fitted], model.adev(tau[fitted]), color="#ff7f0e", lw=1.8,
              label="published model: white noise alone" if white_only else "selected model")
    low_b, high_b = getattr(bound, "tau_range_s", model.tau_range_s)  # the overbound bounds its own range
    bounded = (tau >= low_b * (1 - 1e-9)) & (tau <= high_b * (1 + 1e-9))
    ax.loglog(tau[bounded], bound.adev(tau[bounded]), color="#7f3fbf", lw=1.5, ls="-.",
              label="overbound (for filters)")
    low_fit, high_fit = model.tau_range_s
    outside = "τ not fitted (outside the model's range)"
    if low_fit > one.tau_s[0] * (1 + 1e-9):
        ax.axvspan(one.tau_s[0], low_fit, color="0.85", alpha=0.6, lw=0, label=outside)
    if high_fit < one.tau_s[-1] * (1 - 1e-9):
        ax.axvspan(high_fit, one.tau_s[-1], color="0.85", alpha=0.6, lw=0, label=outside)


def _draw_model_residuals(ax, rax, one: AllanResult, model) -> None:
    """An axis's bottom panel of :func:`plot_noise_model`: the normalised residuals, and the misfit τ in both panels."""
    residuals = np.asarray(model.fit_quality.normalised_residuals, dtype=float)
    rtau = _residual_taus(one, model)
    rax.axhspan(-1.0, 1.0, color="0.55", alpha=0.25, lw=0, label="±1σ")
    rax.axhline(0.0, color="0.3", lw=0.8)
    rax.semilogx(rtau, residuals, color="black", marker=".", ms=3, lw=0.9, label="normalised residual")
    half_step = math.sqrt(float(np.median(one.tau_s[1:] / one.tau_s[:-1]))) if one.tau_s.size > 1 else 1.1
    for start, end in model.fit_quality.misfit_tau_s:
        for a in (ax, rax):  # half a grid step either side, so a one-point range shows
            a.axvspan(start / half_step, end * half_step, color="#d62728", alpha=0.15, lw=0, label="misfit τ range")
    limit = max(3.0, min(float(np.nanmax(np.abs(residuals))) * 1.15, 12.0)) if residuals.size else 3.0
    rax.set_ylim(-limit, limit)
