"""Benchmark: the selected noise model's cost on a 5 h, 100 Hz channel, beside the Allan deviation it starts from.

One synthetic gyro channel (white + flicker + rate random walk + a
Gauss-Markov process, 1.8 million samples) goes through
``allan_deviation(taus="dense", noise_model="auto")``, the legacy
``fit_noise_model`` and ``slope_method``, and ``fit_selected_model`` (all 48
default candidates) with ``overbound``; the best of ``--repeats`` times is
printed with the ratio to the Allan deviation's.

Exits 1 if the fit with model selection and overbound of a run's six
channels (gyro and accelerometer, three axes) takes more than
``--max-seconds`` (5).

Usage::

    python bench/bench_noise_model.py [--hours 5] [--fs 100] [--repeats 2]
"""

from __future__ import annotations

import argparse
import sys

import numpy as np
from bench_allan import _best_time as _best  # same folder: the one best-of-N timer

from imuchar_helpers.analysis.allan import allan_deviation
from imuchar_helpers.analysis.noise import flicker_noise, gauss_markov_noise, random_walk_noise, white_noise
from imuchar_helpers.analysis.noise_model import fit_selected_model, overbound
from imuchar_helpers.analysis.noise_terms import fit_noise_model, slope_method


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--hours", type=float, default=5.0)
    parser.add_argument("--fs", type=float, default=100.0)
    parser.add_argument("--repeats", type=int, default=2)
    parser.add_argument("--max-seconds", type=float, default=5.0)
    args = parser.parse_args(argv)
    fs = args.fs
    n = int(args.hours * 3600 * fs)
    rng = np.random.default_rng(952)
    rate = (white_noise(n, fs, 0.15 / 60, rng=rng) + flicker_noise(n, fs, 5 / 3600, rng=rng)
            + random_walk_noise(n, fs, 25 / 216000, rng=rng) + gauss_markov_noise(n, fs, 10 / 3600, 30.0, rng=rng))
    allan_deviation(rate[:10_000], fs)  # warm-up (numba)
    t_allan, result = _best(lambda: allan_deviation(rate, fs, taus="dense", noise_model="auto"), args.repeats)
    t_legacy, _ = _best(lambda: (fit_noise_model(result, rate_unit="deg/s"), slope_method(result, rate_unit="deg/s")),
                        args.repeats)
    t_model, model = _best(lambda: fit_selected_model(result, fs=fs), args.repeats)
    t_over, _ = _best(lambda: overbound(result, model), args.repeats)
    total = t_model + t_over
    print(f"{n:,} samples ({args.hours:g} h at {fs:g} Hz), {result.tau_s.size} τ points, "
          f"{len(model.candidates)} candidates; selected "
          f"{'+'.join(list(model.terms) + [f'GM{i + 1}' for i in range(len(model.gauss_markov))])}")
    print(f"  allan_deviation (dense, auto EDF) {t_allan:7.2f} s  1.00×")
    print(f"  slope_method + fit_noise_model    {t_legacy:7.2f} s  {t_legacy / t_allan:.2f}×")
    print(f"  fit_selected_model + overbound    {total:7.2f} s  {total / t_allan:.2f}×  per channel; "
          f"{6 * total:.2f} s for a run's 6 channels (gyro and accel, 3 axes; limit {args.max_seconds:g} s)")
    if 6 * total > args.max_seconds:
        print(f"FAIL: the selected-model fit takes {6 * total:.2f} s for 6 channels, over {args.max_seconds:g} s")
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
