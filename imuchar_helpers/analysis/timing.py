"""Timing diagnostics: how regularly a run was sampled.

A logger that polls several IMUs in one loop has steps of, say, 51 ± 12 ms
rather than a clean 50 ms. Methods that assume a uniform grid (Allan variance,
Welch PSD) and integrals over time (angle drift) depend on knowing this.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from imuchar_helpers.analysis.windowed import BLOCK, block_mean_std, block_starts
from imuchar_helpers.errors import ImucharError

#: A step longer than this many median steps counts as a gap.
GAP_FACTOR = 3.0


@dataclass(frozen=True)
class TimingDiagnostics:
    """Sampling statistics of one run (all times in s, rates in Hz).

    ``n_gaps`` counts steps longer than ``gap_threshold_s`` (``GAP_FACTOR`` × the
    median step); ``n_repeated`` steps of exactly zero; ``n_backwards`` negative steps.
    """

    n_samples: int
    duration_s: float
    mean_rate_hz: float
    step_mean_s: float
    step_std_s: float
    step_median_s: float
    step_min_s: float
    step_max_s: float
    gap_threshold_s: float
    n_gaps: int
    largest_gap_s: float
    gap_total_s: float
    n_repeated: int
    n_backwards: int

    @property
    def jitter_fraction(self) -> float:
        """Step standard deviation relative to the mean step."""
        return self.step_std_s / self.step_mean_s if self.step_mean_s > 0 else float("nan")

    def to_dict(self) -> dict:
        """The diagnostics as plain JSON types."""
        return {k: (float(v) if isinstance(v, float) else int(v)) for k, v in asdict(self).items()}


def timing_diagnostics(time_s: np.ndarray) -> TimingDiagnostics:
    """Summarise the sample times of a run.

    Parameters
    ----------
    time_s : array_like
        Sample times, s, in file order (not sorted here: backwards steps are counted).

    Returns
    -------
    TimingDiagnostics
        Counts, duration, mean rate and step statistics.

    Examples
    --------
    >>> d = timing_diagnostics(np.arange(0, 10, 0.05))
    >>> round(d.mean_rate_hz, 6), d.n_gaps
    (20.0, 0)
    """
    time_s = np.asarray(time_s, dtype=float)
    if time_s.ndim != 1 or time_s.size < 2:
        raise ImucharError(f"timing needs at least two samples, got {time_s.size}; check that the run has data")
    # One full-length temporary (the steps): every statistic but the median is taken in blocks, then the
    # median in place (it reorders the steps, which the order-free gap statistics do not mind).
    steps = np.diff(time_s)
    mean, std = block_mean_std(steps)
    counts = {"min": np.inf, "max": -np.inf, "repeated": 0, "backwards": 0}
    for s in block_starts(steps.size, BLOCK):
        piece = steps[s:s + BLOCK]
        counts["min"], counts["max"] = min(counts["min"], float(piece.min())), max(counts["max"], float(piece.max()))
        counts["repeated"] += int(np.count_nonzero(piece == 0))
        counts["backwards"] += int(np.count_nonzero(piece < 0))
    median = float(np.median(steps, overwrite_input=True))
    threshold = GAP_FACTOR * median if median > 0 else float("inf")
    gap_steps = np.concatenate([piece[piece > threshold] for piece in
                                (steps[s:s + BLOCK] for s in block_starts(steps.size, BLOCK))])
    del steps
    duration = float(time_s[-1] - time_s[0])
    return TimingDiagnostics(
        n_samples=int(time_s.size),
        duration_s=duration,
        mean_rate_hz=float((time_s.size - 1) / duration) if duration > 0 else float("nan"),
        step_mean_s=mean,
        step_std_s=std if time_s.size > 2 else 0.0,
        step_median_s=median,
        step_min_s=counts["min"],
        step_max_s=counts["max"],
        gap_threshold_s=float(threshold),
        n_gaps=int(gap_steps.size),
        largest_gap_s=float(gap_steps.max()) if gap_steps.size else 0.0,
        gap_total_s=float((gap_steps - median).sum()) if gap_steps.size else 0.0,
        n_repeated=counts["repeated"],
        n_backwards=counts["backwards"],
    )


def timing_table(diagnostics: TimingDiagnostics):
    """The diagnostics as a two-column table (quantity, value with unit) for the report."""
    import pandas as pd

    d = diagnostics
    rows = [
        ("samples", f"{d.n_samples:,}"),
        ("duration", f"{d.duration_s:,.1f} s ({d.duration_s / 3600:.3f} h)"),
        ("mean rate", f"{d.mean_rate_hz:.4f} Hz"),
        ("step mean ± std", f"{d.step_mean_s * 1e3:.3f} ± {d.step_std_s * 1e3:.3f} ms"),
        ("step median (min, max)", f"{d.step_median_s * 1e3:.3f} ms ({d.step_min_s * 1e3:.3f}, "
                                   f"{d.step_max_s * 1e3:.3f})"),
        (f"gaps (> {GAP_FACTOR:g} × median = {d.gap_threshold_s * 1e3:.1f} ms)", f"{d.n_gaps} (largest "
                                                                                 f"{d.largest_gap_s:.3f} s)"),
        ("repeated timestamps", f"{d.n_repeated}"),
        ("backwards steps", f"{d.n_backwards}"),
    ]
    return pd.DataFrame(rows, columns=["quantity", "value"]).set_index("quantity")


def missing_samples(time_s: np.ndarray) -> int:
    """Samples missing from a nominally uniform record: ``round(span / median step) + 1 − n``, at least 0.

    A dropped message leaves a step of about two median steps; the span over the
    median step counts the samples a gap-free record of the same length would hold.
    """
    time_s = np.asarray(time_s, dtype=float)
    if time_s.size < 3:
        return 0
    ordered = np.sort(time_s)
    median = float(np.median(np.diff(ordered)))
    if median <= 0:
        return 0
    return max(int(round((ordered[-1] - ordered[0]) / median)) + 1 - time_s.size, 0)


@dataclass(frozen=True)
class ClockComparison:
    """The run's clock against a second clock of the same samples (a bag's header stamp against its receive time).

    ``offset_*_s`` are statistics of ``other − clock`` (for header stamp against
    receive time: the latency from measurement to recording). ``n_out_of_order``
    counts samples that the two clocks put in a different order (the other clock
    steps back while the run's clock steps forward); ``missing_*`` are
    :func:`missing_samples` of each clock (dropped messages), and ``n_gaps_*`` the
    steps longer than ``GAP_FACTOR`` median steps.
    """

    clock: str
    other: str
    n_samples: int
    offset_mean_s: float
    offset_std_s: float
    offset_min_s: float
    offset_max_s: float
    n_out_of_order: int
    n_repeated_other: int
    missing_clock: int
    missing_other: int
    n_gaps_clock: int
    n_gaps_other: int
    step_std_clock_s: float
    step_std_other_s: float

    def to_dict(self) -> dict:
        """The comparison as plain JSON types."""
        return {k: (v if isinstance(v, str) else float(v) if isinstance(v, float) else int(v)) for k,
                v in asdict(self).items()}


def clock_comparison(time_s: np.ndarray, other_s: np.ndarray, *, clock: str = "header stamp",
                     other: str = "receive time") -> ClockComparison:
    """Compare two clocks of the same samples, both in s and in the run's sample order.

    Parameters
    ----------
    time_s, other_s : array_like
        The run's sample times and the other clock's times of the same samples.
    clock, other : str
        Their names, for the report.

    Returns
    -------
    ClockComparison

    Examples
    --------
    >>> t = np.arange(0, 1, 0.01)
    >>> c = clock_comparison(t, t + 0.002)
    >>> round(c.offset_mean_s, 6), c.n_out_of_order
    (0.002, 0)
    """
    time_s, other_s = np.asarray(time_s, dtype=float), np.asarray(other_s, dtype=float)
    if time_s.shape != other_s.shape or time_s.size < 2:
        raise ImucharError(f"clock comparison needs two clocks of the same samples (got {time_s.size} and "
                           f"{other_s.size}); check the reader")
    offset = other_s - time_s
    own, theirs = timing_diagnostics(time_s), timing_diagnostics(np.sort(other_s))
    other_steps = np.diff(other_s)
    return ClockComparison(
        clock=clock, other=other, n_samples=int(time_s.size),
        offset_mean_s=float(offset.mean()), offset_std_s=float(offset.std(ddof=1)),
        offset_min_s=float(offset.min()), offset_max_s=float(offset.max()),
        n_out_of_order=int((other_steps < 0).sum()), n_repeated_other=int((other_steps == 0).sum()),
        missing_clock=missing_samples(time_s), missing_other=missing_samples(other_s),
        n_gaps_clock=own.n_gaps, n_gaps_other=theirs.n_gaps,
        step_std_clock_s=own.step_std_s, step_std_other_s=theirs.step_std_s,
    )


def clock_table(comparison: ClockComparison):
    """The comparison as a table (quantity; the run's clock; the other clock) for the report."""
    import pandas as pd

    c = comparison
    rows = [
        ("step std", f"{c.step_std_clock_s * 1e3:.3f} ms", f"{c.step_std_other_s * 1e3:.3f} ms"),
        (f"gaps (> {GAP_FACTOR:g} × median step)", f"{c.n_gaps_clock}", f"{c.n_gaps_other}"),
        ("missing samples (span / median step + 1 − n)", f"{c.missing_clock}", f"{c.missing_other}"),
        ("out of order against the other clock", "0 (the run is in this clock's order)", f"{c.n_out_of_order}"),
        ("repeated times", "see the timing table", f"{c.n_repeated_other}"),
        (f"{c.other} − {c.clock}: mean ± std", f"{c.offset_mean_s * 1e3:.3f} ± {c.offset_std_s * 1e3:.3f} ms", ""),
        (f"{c.other} − {c.clock}: min, max", f"{c.offset_min_s * 1e3:.3f}, {c.offset_max_s * 1e3:.3f} ms", ""),
    ]
    return pd.DataFrame(rows, columns=["quantity", c.clock, c.other]).set_index("quantity")


def nominal_rate_hz(time_s: np.ndarray, *, tolerance: float = 0.005) -> float:
    """The nominal rate of a record, Hz: the round number that 1 / median step rounds to.

    The median step ignores gaps and dropouts (a 250 Hz sensor whose log misses samples has a mean rate
    of 248 Hz but a median step of 4.000 ms). Its inverse is rounded to one, two, three or four significant
    digits, the first that lies within ``tolerance`` (0.5 %) of it: 99.67 Hz is 100 Hz, 248.3 Hz is 250 Hz
    when the median step is 4 ms, and 19.6 Hz stays 19.6.

    >>> round(nominal_rate_hz(np.cumsum(np.r_[0, np.full(999, 0.004), 0.02, np.full(500, 0.004)])), 6)
    250.0
    >>> nominal_rate_hz(np.arange(1000) * 0.010033)
    100.0
    """
    t = np.asarray(time_s, dtype=float)
    if t.size < 2:
        raise ImucharError(f"nominal_rate_hz: {t.size} sample(s); a rate needs two")
    step = float(np.median(np.diff(t)))
    if not step > 0:
        raise ImucharError("nominal_rate_hz: the median time step is not positive; check the time column")
    rate = 1.0 / step
    for digits in (1, 2, 3, 4):
        rounded = float(f"{rate:.{digits}g}")
        if abs(rounded - rate) <= tolerance * rate:
            return rounded
    return float(f"{rate:.5g}")
