"""The Allan deviation of rate data, :func:`allan_deviation`: grid, kernels and confidence put together."""

from __future__ import annotations

import numpy as np

import imuchar_helpers.progress as progress
from imuchar_helpers.analysis.allan.confidence import chi2_bounds, edf_per_estimate, resolve_alpha
from imuchar_helpers.analysis.allan.grids import averaging_factors
from imuchar_helpers.analysis.allan.inputs import as_rate_matrix
from imuchar_helpers.analysis.allan.kernels import BLOCK_SAMPLES, HAS_NUMBA, allan_variances
from imuchar_helpers.analysis.allan.result import AllanResult
from imuchar_helpers.errors import ImucharError, positive_rate

__all__ = ["allan_deviation"]


def allan_deviation(
    rate,
    fs,
    *,
    taus="octave",
    confidence: float = 0.683,
    overlapping: bool = True,
    noise_model="white",
    engine: str = "auto",
    block_samples: int = BLOCK_SAMPLES,
) -> AllanResult:
    r"""Allan deviation of rate data, with χ² confidence bounds.

    Overlapping estimator, NIST SP 1065 eq. (11), on the phase
    ``x_k = (1/fs)·Σ_{j<k} (r_j − r̄)`` (k = 0..N):

    .. math::

        \sigma^2(m\tau_0) = \frac{1}{2 (m\tau_0)^2 (N+1-2m)}
            \sum_{i=0}^{N-2m} (x_{i+2m} - 2x_{i+m} + x_i)^2

    which equals ``allantools.oadev(rate, rate=fs, data_type="freq", taus=...)``.
    With ``overlapping=False`` the sum runs over i = 0, m, 2m, ... (eq. 7,
    ``allantools.adev``).

    Parameters
    ----------
    rate : array_like
        Rate samples in any unit (deg/s, rad/s, m/s²): shape (N,) for one
        channel or (N, n_channels) with channels in columns. No NaN/inf.
    fs : float
        Uniform sampling rate, Hz (see :func:`uniform_rate` for jittered data).
    taus : {"octave", "decade", "dense"} or int or array_like, default "octave"
        τ grid, see :func:`averaging_factors`. The largest τ has N − 2m ≥ 1.
    confidence : float, default 0.683
        Two-sided confidence level of ``lower``/``upper`` (0.683 ≈ ±1σ).
    overlapping : bool, default True
        Overlapping (eq. 11) or plain non-overlapping (eq. 7) estimator.
    noise_model : str or int, default "white"
        Noise type for Greenhall's EDF: "white" (α = 0, white rate noise, the
        default), "flicker" (α = −1), "random_walk" (α = −2), "white_pm"
        (α = 2), "flicker_pm" (α = 1), an int α, or "auto" to pick α ∈ {0, −1,
        −2} per τ and channel from the local slope of σ(τ) (see
        ``_auto_alpha``). With a fixed model the EDF depends only on (m, N), so
        it is computed once per τ for all channels. Use "auto" when the bounds
        feed noise-term estimates: white-noise EDF overstates the confidence in
        the flicker and random-walk regions.
    engine : {"auto", "numba", "numpy"}, default "auto"
        Overlapping-sum kernel. "numba": one fused, compiled pass over the
        phase per block for all τ (no buffers); "numpy": cache-blocked numpy
        (three vector operations per sample and τ, block-sized buffers only).
        "auto" uses numba when it is installed. Both agree with allantools to
        rounding (~1e-15).
    block_samples : int, default 65536
        Cache block size of the numpy kernel (tuning only; the result does not
        depend on it beyond rounding).

    Returns
    -------
    AllanResult
        ``adev``, ``lower``, ``upper`` in the input unit; ``tau_s`` in s.

    Raises
    ------
    ImucharError
        Fewer than 3 samples, NaN/inf in a channel, fs ≤ 0, a shape that is not
        (N,) or (N, n_channels), or no τ in range.

    References
    ----------
    NIST SP 1065 eqs. (7), (11), (45); Greenhall & Riley (2003); IEEE Std 952 Annex C.

    Examples
    --------
    >>> rng = np.random.default_rng(0)
    >>> result = allan_deviation(rng.standard_normal(20_000), 20.0)
    >>> bool(abs(result.adev[0] - 1.0) < 0.02)   # white noise: σ(τ0) = std
    True
    """
    fs = positive_rate(fs, "allan_deviation")
    alpha_fixed, fused, block_samples = _check_options(confidence, block_samples, noise_model, engine)
    # Finiteness is checked through the mean and the phase end (a NaN/inf anywhere propagates to both),
    # which avoids a full-length boolean temporary on long records.
    values, one_d = as_rate_matrix(rate, "allan_deviation", check_finite=False)
    n_samples, n_channels = values.shape
    if n_samples < 3:
        raise ImucharError(
            f"record too short for Allan deviation: {n_samples} samples, need at least 3 (N − 2m ≥ 1 at m = 1)"
        )
    ms = averaging_factors(n_samples, fs, taus, overlapping=overlapping)
    n_phase = n_samples + 1

    with progress.step(f"Allan deviation ({n_channels} channel(s), {ms.size} τ)", samples=n_samples * n_channels):
        avar, n_terms = allan_variances(values, ms, n_samples, overlapping, fused, block_samples)
    adev = np.sqrt(avar)
    tau_s = ms / fs

    edf, model_name = edf_per_estimate(ms, n_phase, overlapping, alpha_fixed, noise_model, tau_s, adev)
    lower, upper = chi2_bounds(adev, edf, float(confidence))

    if one_d:
        adev, lower, upper, edf = adev[:, 0], lower[:, 0], upper[:, 0], edf[:, 0]
    return AllanResult(
        tau_s=tau_s,
        adev=adev,
        lower=lower,
        upper=upper,
        n_terms=np.asarray(n_terms, dtype=np.int64),
        edf=edf,
        fs_hz=fs,
        confidence=float(confidence),
        overlapping=bool(overlapping),
        noise_model=model_name,
        m=ms,
    )


def _check_options(confidence, block_samples, noise_model, engine: str) -> tuple[int | None, bool, int]:
    """The options of :func:`allan_deviation`, checked.

    Returns the fixed Greenhall α (None for "auto"), whether the compiled kernel runs, and the block size.
    """
    if not (isinstance(confidence, (float, int)) and 0.0 < float(confidence) < 1.0):
        raise ImucharError(f"allan_deviation: confidence must be in (0, 1), got {confidence!r}")
    block_samples = int(block_samples)
    if block_samples < 16:
        raise ImucharError(f"allan_deviation: block_samples must be ≥ 16, got {block_samples}")
    alpha_fixed = resolve_alpha(noise_model)
    if engine not in ("auto", "numba", "numpy"):
        raise ImucharError(f"allan_deviation: engine={engine!r} is not known; use 'auto', 'numba' or 'numpy'")
    if engine == "numba" and not HAS_NUMBA:
        raise ImucharError("allan_deviation: engine='numba' but numba is not installed; use engine='numpy'")
    fused = HAS_NUMBA and engine != "numpy"
    return alpha_fixed, fused, block_samples
