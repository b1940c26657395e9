"""Benchmark: imuchar_helpers.analysis.allan.allan_deviation against allantools.oadev.

Builds a white-noise rate channel (default 10 million samples at 20 Hz), times
both with octave τ in this process (best of ``--repeats``, after a warm-up that
also compiles the numba kernel), checks that they agree to 1e-9, prints
samples per second and the speed ratio, and the peak extra memory of each
(tracemalloc, measured in separate runs so it does not slow the timings).

Exits 1 if allan_deviation is less than ``--min-ratio`` (10) times faster.

Then the dense τ grid at large N (``--dense-samples``, default 20 million,
100 τ per decade): the compiled kernel against the plain numpy method (a
vectorised second difference per τ) and against the memory-bandwidth limit of
any method that reads the record once per τ; exits 1 if the kernel is slower
than numpy.

Usage::

    python bench/bench_allan.py [--samples 10_000_000] [--repeats 3] [--engine auto]
"""

from __future__ import annotations

import argparse
import sys
import time
import tracemalloc

import allantools
import numpy as np

from imuchar_helpers.analysis.allan import allan_deviation

FS_HZ = 20.0


def _best_time(function, repeats: int):
    best, value = float("inf"), None
    for _ in range(repeats):
        start = time.perf_counter()
        value = function()
        best = min(best, time.perf_counter() - start)
    return best, value


def _peak_extra_bytes(function) -> int:
    tracemalloc.start()
    tracemalloc.reset_peak()
    baseline = tracemalloc.get_traced_memory()[0]
    function()
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    return peak - baseline


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--samples", type=int, default=10_000_000, help="rate samples (default 10_000_000)")
    parser.add_argument("--repeats", type=int, default=3, help="timed repeats, best taken (default 3)")
    parser.add_argument("--engine", default="auto", choices=("auto", "numba", "numpy"), help="allan_deviation kernel")
    parser.add_argument("--min-ratio", type=float, default=10.0, help="required speed-up (default 10)")
    parser.add_argument("--seed", type=int, default=20150101)
    parser.add_argument("--dense-samples", type=int, default=20_000_000, help="samples of the dense-grid comparison")
    parser.add_argument("--dense-per-decade", type=int, default=100, help="τ per decade of the dense-grid comparison")
    args = parser.parse_args(argv)

    rate = np.random.default_rng(args.seed).normal(0.0, 0.012, args.samples)  # deg/s, like the thesis's Epson
    allan_deviation(rate[:10_000], FS_HZ, engine=args.engine)  # warm-up: compiles or loads the numba kernel

    ours_s, ours = _best_time(lambda: allan_deviation(rate, FS_HZ, taus="octave", engine=args.engine), args.repeats)
    theirs_s, theirs = _best_time(
        lambda: allantools.oadev(rate, rate=FS_HZ, data_type="freq", taus="octave"), args.repeats
    )
    tau, adev, _, n_terms = theirs
    same_grid = np.array_equal(tau, ours.tau_s) and np.array_equal(n_terms, ours.n_terms)
    worst = float(np.max(np.abs(ours.adev / adev - 1.0))) if same_grid else float("inf")
    ratio = theirs_s / ours_s

    ours_bytes = _peak_extra_bytes(lambda: allan_deviation(rate, FS_HZ, taus="octave", engine=args.engine))
    theirs_bytes = _peak_extra_bytes(lambda: allantools.oadev(rate, rate=FS_HZ, data_type="freq", taus="octave"))

    print(f"samples: {args.samples:,} at {FS_HZ:g} Hz, octave taus: {ours.tau_s.size}, engine: {args.engine}")
    print(f"allan_deviation : {ours_s:8.3f} s  {args.samples / ours_s:14,.0f} samples/s  "
          f"peak extra memory {ours_bytes / 2**20:8.1f} MiB")
    print(f"allantools.oadev: {theirs_s:8.3f} s  {args.samples / theirs_s:14,.0f} samples/s  "
          f"peak extra memory {theirs_bytes / 2**20:8.1f} MiB")
    print(f"speed ratio: {ratio:.1f}x (required {args.min_ratio:g}x)")
    print(f"largest relative difference of ADEV: {worst:.2e} (required < 1e-9)")
    if not same_grid or worst >= 1e-9:
        print("FAIL: results differ from allantools", file=sys.stderr)
        return 1
    if ratio < args.min_ratio:
        print(f"FAIL: speed ratio {ratio:.1f} < {args.min_ratio:g}", file=sys.stderr)
        return 1
    return dense_grid(args.dense_samples, args.dense_per_decade, rate_seed=args.seed)


def _numpy_plain(phase: np.ndarray, ms: np.ndarray) -> np.ndarray:
    """The simple method: one vectorised second difference (two temporaries) and a dot product per τ."""
    out = np.empty(ms.size)
    for j, m in enumerate(ms):
        second = phase[2 * m:] - 2.0 * phase[m:-m] + phase[:-2 * m]
        out[j] = np.einsum("i,i->", second, second)
    return out


def dense_grid(n_samples: int, per_decade: int, *, rate_seed: int) -> int:
    """The dense τ grid at large N: our kernels against the plain numpy method and the memory-bandwidth limit.

    The limit is one read of the phase per τ (n·8 bytes at the bandwidth of a plain ``numpy.sum`` pass, measured
    here): no method that visits the record once per τ can beat it. Fails (1) if our kernel is slower than numpy.
    """
    from imuchar_helpers.analysis.allan import averaging_factors
    from imuchar_helpers.analysis.allan.kernels import _oavar_sums_fused, _phase_fused, numba

    rate = np.random.default_rng(rate_seed).normal(0.0, 0.012, n_samples)
    phase = np.empty(n_samples + 1)
    _phase_fused(rate, float(rate.mean()), phase) if numba is not None else np.cumsum(rate - rate.mean(), out=phase[1:])
    phase[0] = 0.0
    del rate
    ms = averaging_factors(n_samples, FS_HZ, per_decade)
    _oavar_sums_fused(phase[:100_000], ms[ms < 40_000][:4])  # compile
    ours_s, ours = _best_time(lambda: _oavar_sums_fused(phase, ms), 1)
    plain_s, plain = _best_time(lambda: _numpy_plain(phase, ms), 1)
    read_s, _ = _best_time(lambda: phase.sum(), 3)
    limit_s = read_s * ms.size
    worst = float(np.max(np.abs(ours / plain - 1.0)))
    print(f"\ndense grid: {n_samples:,} samples, {per_decade} τ per decade ({ms.size} τ)")
    print(f"  compiled kernel        : {ours_s:8.2f} s")
    print(f"  plain numpy per τ      : {plain_s:8.2f} s   (ours is {plain_s / ours_s:.1f}x faster)")
    print(f"  one read of the phase per τ (bandwidth limit, {phase.nbytes / read_s / 1e9:.1f} GB/s): {limit_s:8.2f} s"
          f"   (ours takes {ours_s / limit_s:.2f}x the limit)")
    print(f"  largest relative difference: {worst:.1e}")
    if worst > 1e-9:
        print("FAIL: the kernels disagree", file=sys.stderr)
        return 1
    if ours_s > plain_s:
        print("FAIL: the compiled kernel is slower than plain numpy on the dense grid", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
