"""Windowed statistics of long records in O(N) time and bounded extra memory.

Every running mean, envelope and block statistic of the chapters goes through
these helpers, so that a 24 h record at 1 kHz (86 million samples per channel,
often a read-only memory map of the run's cache, see ``io/cache/``) costs a
few passes over the data and never a full-length temporary per step:

* :func:`window_means` gives the mean of ``x[s : s + width]`` for any set of
  window starts ``s`` from prefix sums evaluated only at the window edges
  (``numpy.add.reduceat`` between consecutive edges, then a running sum of
  those few partial sums). That is O(N + number of windows), whatever the
  width, where ``numpy.convolve`` with a width-``W`` kernel costs O(N·W).
  Cancellation: the prefix sums are taken of ``x − offset`` (pass the series
  mean), so they grow like a random walk of the deviations, not like N·mean;
  the error of a window mean is then of order ``eps·√N·std`` (tested against
  the direct sum to 1e-12 of the std).
* :func:`minmax_envelope` gives per-bin minimum and maximum with the bins of
  ``plotting.common.envelope``, reading the series in blocks.
* :func:`block_mean_std` is the two-pass mean and sample standard deviation
  of a column, each pass in blocks (no full-length deviations array).
* :func:`group_medians` is the median of each group of a sorted label array,
  one sort-free slice per group (O(N log N) overall), where masking the whole
  record once per group is O(N·groups).

References
----------
.. [1] N. J. Higham, "Accuracy and Stability of Numerical Algorithms", 2nd ed.,
   SIAM, 2002, ch. 4 (summation error of running and blocked sums).
"""

from __future__ import annotations

import numpy as np

#: Samples per block of the streaming passes: 1 Mi float64 = 8 MiB of temporaries at most.
BLOCK = 1 << 20


def block_starts(n: int, block: int | None = None) -> range:
    """The first index of each block of ``block`` (default ``BLOCK``) samples covering ``0..n``."""
    return range(0, int(n), int(block or BLOCK))


def window_means(x, starts, width: int, *, offset: float = 0.0) -> np.ndarray:
    """Mean of ``x[s : s + width] − offset`` for each window start ``s``, in O(N) time.

    Parameters
    ----------
    x : array_like
        One channel, 1-D (a memory map is read, not copied).
    starts : array_like of int
        Window starts, each with ``s + width ≤ len(x)``; any order.
    width : int
        Window length, samples (≥ 1).
    offset : float, default 0
        Subtracted from every sample before summing (pass the series mean to
        keep the prefix sums small; see the module docstring).

    Returns
    -------
    numpy.ndarray
        One mean per start, in the unit of ``x``.
    """
    x = np.asarray(x)
    starts = np.asarray(starts, dtype=np.int64)
    width = int(width)
    if starts.size == 0:
        return np.zeros(0)
    edges = np.unique(np.concatenate([starts, starts + width]))
    # Sums of x − offset between consecutive edges, then prefix sums at the edges.
    pieces = np.empty(edges.size - 1)
    for i in range(edges.size - 1):
        a, b = int(edges[i]), int(edges[i + 1])
        pieces[i] = _sum_minus(x, a, b, offset)
    prefix = np.concatenate([[0.0], np.cumsum(pieces)])
    lo = np.searchsorted(edges, starts)
    hi = np.searchsorted(edges, starts + width)
    return (prefix[hi] - prefix[lo]) / width


def _sum_minus(x: np.ndarray, a: int, b: int, offset: float) -> float:
    """Σ (x[a:b] − offset), blocked so no temporary exceeds ``BLOCK`` samples."""
    total = 0.0
    for s in range(a, b, BLOCK):
        e = min(b, s + BLOCK)
        total += float(np.sum(x[s:e], dtype=np.float64)) - offset * (e - s)
    return total


def minmax_envelope(values, edges) -> tuple[np.ndarray, np.ndarray]:
    """Minimum and maximum of ``values[edges[i] : edges[i + 1]]`` for each bin, read in blocks.

    Equal to ``numpy.minimum.reduceat(values, edges[:-1])`` (and maximum) for
    strictly increasing ``edges`` ending at ``len(values)``.
    """
    values = np.asarray(values)
    edges = np.asarray(edges, dtype=np.int64)
    n_bins = edges.size - 1
    lo = np.empty(n_bins)
    hi = np.empty(n_bins)
    # Group bins into chunks of about BLOCK samples; reduceat inside each chunk.
    i = 0
    while i < n_bins:
        j = int(np.searchsorted(edges, edges[i] + BLOCK, side="right")) - 1
        j = min(max(j, i + 1), n_bins)
        chunk = values[edges[i]:edges[j]]
        local = edges[i:j] - edges[i]
        lo[i:j] = np.minimum.reduceat(chunk, local)
        hi[i:j] = np.maximum.reduceat(chunk, local)
        i = j
    return lo, hi


def block_mean_std(x, *, ddof: int = 1) -> tuple[float, float]:
    """Mean and standard deviation of one channel, two passes in blocks.

    The second pass sums squared deviations from the first pass's mean (the
    two-pass algorithm, accurate for channels with a large offset such as an
    accelerometer reading gravity), block by block.
    """
    x = np.asarray(x)
    n = x.shape[0]
    if n == 0:
        return float("nan"), float("nan")
    total = 0.0
    for s in block_starts(n):
        total += float(np.sum(x[s:s + BLOCK], dtype=np.float64))
    mean = total / n
    squares = 0.0
    for s in block_starts(n):
        d = x[s:s + BLOCK] - mean
        squares += float(np.dot(d, d)) if d.size < 64 else float(np.einsum("i,i->", d, d))
    return mean, float(np.sqrt(squares / max(n - ddof, 1)))


def group_medians(values, groups, n_groups: int) -> np.ndarray:
    """Median of ``values`` within each label ``0..n_groups-1`` of a non-decreasing ``groups``; inf where empty."""
    values = np.asarray(values)
    groups = np.asarray(groups)
    bounds = np.searchsorted(groups, np.arange(n_groups + 1))
    out = np.full(n_groups, np.inf)
    for g in range(n_groups):
        a, b = bounds[g], bounds[g + 1]
        if b > a:
            out[g] = np.median(values[a:b])
    return out
