"""Benchmark: the windowed statistics of the chapters against the direct methods they replaced.

In one run, at 1 kHz and growing record lengths, it times

* the static figure's 60 s running mean: ``numpy.convolve`` with a
  60,000-sample kernel (the old O(N·W) method, only at the short lengths it
  can finish) against ``analysis.windowed.window_means`` (O(N));
* the quiet-level search of the vibration segmentation: a full mask per block
  (old, O(N²/block)) against one slice per block;
* the whole ``find_segments`` and ``running_std``;

and prints the seconds, the ratio old/new and the scaling exponent
``d log(time) / d log(N)`` of each method between the sizes measured.

Usage::

    python bench/bench_windowed.py [--minutes 1 4 15 60] [--old-max-minutes 4]
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from imuchar_helpers.analysis.segmentation import find_segments
from imuchar_helpers.analysis.segmentation.detection import _quiet_level, _running_rms
from imuchar_helpers.analysis.vibration import running_std
from imuchar_helpers.analysis.windowed import window_means

FS = 1000.0


def _timed(function) -> float:
    start = time.perf_counter()
    function()
    return time.perf_counter() - start


def _old_running_mean(x, window, max_points=4000):
    running = np.convolve(x - x.mean(), np.ones(window) / window, mode="valid")
    return running[:: max(1, running.size // max_points)]


def _new_running_mean(x, window, max_points=4000):
    size = x.size - window + 1
    return window_means(x, np.arange(0, size, max(1, size // max_points)), window, offset=float(x.mean()))


def _old_quiet_medians(rms, t, block_s):
    block = np.floor((t - t[0]) / block_s).astype(int)
    return np.array([np.median(rms[block == b]) if np.any(block == b) else np.inf for b in range(int(block[-1]) + 1)])


def _exponent(sizes, seconds):
    if len(sizes) < 2:
        return float("nan")
    return float(np.polyfit(np.log(sizes), np.log(np.maximum(seconds, 1e-6)), 1)[0])


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--minutes", type=float, nargs="+", default=[1, 4, 15, 60])
    parser.add_argument("--old-max-minutes", type=float, default=4.0, help="longest record the old methods are run on")
    args = parser.parse_args(argv)
    rng = np.random.default_rng(13)
    rows = {}
    for minutes in args.minutes:
        n = int(minutes * 60 * FS)
        t = np.arange(n) / FS
        x = 0.01 * rng.standard_normal(n)
        x[(t > 0.3 * t[-1]) & (t < 0.6 * t[-1])] *= 5.0
        window = int(60 * FS)
        old_ok = minutes <= args.old_max_minutes
        row = rows[minutes] = {"n": n}
        row["mean_new"] = _timed(lambda: _new_running_mean(x, window))
        if old_ok:
            row["mean_old"] = _timed(lambda: _old_running_mean(x, window))
            drawn_old, drawn_new = _old_running_mean(x, window), _new_running_mean(x, window)
            row["mean_diff"] = float(np.max(np.abs(drawn_old - drawn_new)) / x.std())
        rms = _running_rms(x, t, 2.0)
        block_s = max(30.0, 4.0)
        row["quiet_new"] = _timed(lambda: _quiet_level(rms, t, block_s))
        if old_ok:
            row["quiet_old"] = _timed(lambda: _old_quiet_medians(rms, t, block_s))
        row["segments"] = _timed(lambda: find_segments(x, t, min_duration_s=30.0))
        row["running_std"] = _timed(lambda: running_std(x, window=50, step=20))
    print(f"windowed statistics at {FS:g} Hz (seconds; 'old' is the replaced method, run up to "
          f"{args.old_max_minutes:g} min)")
    header = f"{'record':>8} {'samples':>11} | {'mean old':>9} {'mean new':>9} {'ratio':>7} {'|Δ|/std':>8} | " \
             f"{'quiet old':>9} {'quiet new':>9} {'ratio':>7} | {'segments':>9} {'run std':>8}"
    print(header)
    print("-" * len(header))
    for minutes, r in rows.items():
        def cell(key, fmt="9.3f"):
            return format(r[key], fmt) if key in r else " " * int(fmt.split(".")[0])
        ratio_mean = f"{r['mean_old'] / r['mean_new']:7.0f}" if "mean_old" in r else " " * 7
        ratio_quiet = f"{r['quiet_old'] / r['quiet_new']:7.0f}" if "quiet_old" in r else " " * 7
        diff = f"{r['mean_diff']:8.1e}" if "mean_diff" in r else " " * 8
        print(f"{minutes:>6g} m {r['n']:>11,} | {cell('mean_old')} {cell('mean_new')} {ratio_mean} {diff} | "
              f"{cell('quiet_old')} {cell('quiet_new')} {ratio_quiet} | {cell('segments')} "
              f"{cell('running_std', '8.3f')}")
    print("scaling exponents (time ∝ N^k):")
    for key, name in (("mean_old", "running mean, convolution"), ("mean_new", "running mean, prefix sums"),
                      ("quiet_old", "quiet level, mask per block"), ("quiet_new", "quiet level, slice per block"),
                      ("segments", "find_segments"), ("running_std", "running_std")):
        pairs = [(r["n"], r[key]) for r in rows.values() if key in r]
        if len(pairs) >= 2:
            print(f"  {name:<30} k = {_exponent(*zip(*pairs)):.2f} over {pairs[0][0]:,}..{pairs[-1][0]:,} samples")
    worst = max((r.get("mean_diff", 0.0) for r in rows.values()), default=0.0)
    return 0 if worst < 1e-12 else 1


if __name__ == "__main__":
    raise SystemExit(main())
