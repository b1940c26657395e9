"""Sentences for the report, written from results so every number in the prose comes from the data."""

from __future__ import annotations

import pandas as pd

from imuchar_helpers.analysis.timing import TimingDiagnostics, timing_diagnostics, timing_table
from imuchar_helpers.units import STANDARD_GRAVITY_M_S2


def timing_sentence(timing: TimingDiagnostics) -> str:
    """One paragraph on how regularly the run was sampled, and what it means for later chapters."""
    text = (
        f"The run has {timing.n_samples:,} samples over {timing.duration_s / 3600:.3f} h, a mean rate of "
        f"{timing.mean_rate_hz:.3f} Hz. Its steps are {timing.step_mean_s * 1e3:.2f} ± {timing.step_std_s * 1e3:.2f} "
        f"ms (jitter {100 * timing.jitter_fraction:.1f} % of the mean step)"
    )
    if timing.n_gaps:
        text += (f", with {timing.n_gaps} gap(s) longer than {timing.gap_threshold_s * 1e3:.0f} ms "
                 f"(the largest {timing.largest_gap_s:.3f} s)")
    text += "."
    if timing.jitter_fraction > 0.05:
        text += (" Steps this irregular matter: integrals over time use the real timestamps, and methods that assume a "
                 "uniform grid (Allan variance, Welch PSD) state how they treat them.")
    else:
        text += " The sampling is regular enough to treat as uniform."
    if timing.n_repeated or timing.n_backwards:
        text += f" It has {timing.n_repeated} repeated and {timing.n_backwards} backwards timestamp(s)."
    return text


def timing_part(time_s) -> tuple[TimingDiagnostics, pd.DataFrame, str]:
    """A record's timing section: its diagnostics (for the metrics), their table and :func:`timing_sentence`.

    Parameters
    ----------
    time_s : array_like
        The record's sample times, s.
    """
    timing = timing_diagnostics(time_s)
    return timing, timing_table(timing), timing_sentence(timing)


def bias_std_sentences(table: pd.DataFrame) -> str:
    """A Markdown list: per device, the largest gyro bias and the gyro noise level, and the accelerometers' noise.

    Works for any axes and sensors present (a device may have a gyro, an
    accelerometer or both, each with one to three axes).
    """
    lines = []
    devices = list(dict.fromkeys(table.index.get_level_values("device")))
    for device in devices:
        part = table.loc[device]
        sensors = part.index.get_level_values("sensor")
        if "gyro" in sensors:
            gyro = part.loc["gyro"]
            worst = gyro["bias"].abs().idxmax()
            which = f"the largest bias is on {worst}" if len(gyro) > 1 else f"the bias ({worst} axis) is"
            lines.append(
                f"- **{device}** gyro: {which} ({gyro.loc[worst, 'bias']:+.5f} deg/s, "
                f"{gyro.loc[worst, 'bias'] * 3600:+.1f} deg/h); the std {_range(gyro['std'], '.5f')} deg/s."
            )
        if "accel" in sensors:
            accel = part.loc["accel"]
            up = accel["bias"].abs().idxmax()
            reading = float(accel.loc[up, "bias"])
            if abs(reading) > 0.5 * STANDARD_GRAVITY_M_S2:
                gravity = f"the {up} axis carries gravity and reads {reading:+.4f} m/s²"
            else:
                gravity = f"no mapped axis carries gravity (the largest reading is {reading:+.4f} m/s², on {up})"
            lines.append(f"- **{device}** accelerometer: std "
                         f"{_range(accel['std'] * 1e3 / STANDARD_GRAVITY_M_S2, '.2f')} mg; {gravity}.")
    with_gyro = [d for d in devices if "gyro" in table.loc[d].index.get_level_values("sensor")]
    if len(with_gyro) == 2:
        stds = [table.loc[d].loc["gyro"]["std"] for d in with_gyro]
        common = [a for a in stds[0].index if a in stds[1].index]
        if common:
            a, b = (s.loc[common].mean() for s in stds)
            quieter, louder, ratio = (with_gyro[0], with_gyro[1], b / a) if a < b else (with_gyro[1], with_gyro[0],
                                                                                        a / b)
            on = "" if len(common) == 3 else f" on {', '.join(common)}"
            lines.append(f"- The {quieter} gyro is the quieter{on}: its mean std is {ratio:.1f}× lower than the "
                         f"{louder}'s.")
    return "\n".join(lines)


def _range(values: pd.Series, fmt: str) -> str:
    """"ranges a–b" over several axes, "is a" for one."""
    if len(values) == 1:
        return f"is {values.iloc[0]:{fmt}}"
    return f"ranges {values.min():{fmt}}–{values.max():{fmt}}"


def clock_sentence(comparison) -> str:
    """One paragraph comparing the run's clock with a second clock of the same samples (a bag's two clocks)."""
    c = comparison
    text = (f"Every sample carries a second time, the {c.other}, beside the {c.clock} this analysis uses. "
            f"The {c.other} runs {c.offset_mean_s * 1e3:.3f} ± {c.offset_std_s * 1e3:.3f} ms after the {c.clock} "
            f"(from {c.offset_min_s * 1e3:.3f} to {c.offset_max_s * 1e3:.3f} ms); its steps scatter by "
            f"{c.step_std_other_s * 1e3:.3f} ms against {c.step_std_clock_s * 1e3:.3f} ms.")
    if c.n_out_of_order:
        text += f" {c.n_out_of_order} sample(s) arrived out of {c.clock} order (sorted here by {c.clock})."
    else:
        text += " No sample arrived out of order."
    text += (f" By the {c.clock}, {c.missing_clock} sample(s) are missing from a gap-free record of the same span "
             f"(dropped messages); by the {c.other}, {c.missing_other}.")
    return text
