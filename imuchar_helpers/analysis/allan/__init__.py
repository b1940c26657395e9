"""Allan deviation of rate signals (gyro in deg/s, accelerometer in m/s²), fast and exact.

The overlapping Allan variance of NIST SP 1065 eq. (11) is computed on the
phase ``x = cumsum(rate)/fs`` (the integrated angle or velocity), exactly as
``allantools.oadev(rate, rate=fs, data_type="freq")`` does, but without its
full-length temporaries per τ: the phase is computed once (the only
full-length array), then streamed in cache-sized blocks, every τ reusing a
block while it is in cache.

* With numba installed (the default engine), a fused compiled kernel reads
  the three phase windows and accumulates the squared second differences in
  registers: about 16× faster than allantools on 10 million samples
  (bench/bench_allan.py).
* Without numba, a blocked numpy kernel does three vector operations per
  sample and τ on block-sized buffers: about 6× faster than allantools.

Both agree with allantools to ~1e-15. Confidence bounds come from Greenhall's
equivalent degrees of freedom and χ² quantiles (NIST SP 1065 sec. 5.3 and
eq. 45), with the EDF computed once per τ.

Conventions
-----------
* ``N`` rate samples give ``N + 1`` phase points (the phase starts at zero).
* ``τ = m/fs`` with an integer averaging factor ``m ≥ 1``. The largest usable
  ``m`` satisfies ``N − 2m ≥ 1``, i.e. the sum has at least two second
  differences; this is the range allantools keeps (it drops single-term
  estimates). A single-term estimate would have one degree of freedom at best.
* The mean rate is removed before integration (as allantools does): it does not
  change the Allan variance in exact arithmetic but keeps the phase small.

References
----------
.. [1] W. J. Riley, "Handbook of Frequency Stability Analysis", NIST Special
   Publication 1065, 2008: eq. (7) non-overlapping and eq. (11) overlapping
   Allan variance; sec. 5.3 and eq. (45) confidence intervals.
.. [2] C. A. Greenhall and W. J. Riley, "Uncertainty of stability variances
   based on finite differences", Proc. 35th PTTI Meeting, 2003 (the EDF
   algorithm implemented by ``allantools.edf_greenhall``).
.. [3] IEEE Std 952-1997, Annex C (Allan variance of inertial sensors).
"""

from imuchar_helpers.analysis.allan.confidence import NOISE_ALPHA, chi2_bounds
from imuchar_helpers.analysis.allan.deviation import allan_deviation
from imuchar_helpers.analysis.allan.grids import DENSE_PER_DECADE, averaging_factors, max_averaging_factor
from imuchar_helpers.analysis.allan.kernels import BLOCK_SAMPLES
from imuchar_helpers.analysis.allan.resample import uniform_rate
from imuchar_helpers.analysis.allan.result import AllanResult

__all__ = [
    "AllanResult",
    "allan_deviation",
    "averaging_factors",
    "max_averaging_factor",
    "chi2_bounds",
    "uniform_rate",
    "NOISE_ALPHA",
    "DENSE_PER_DECADE",
    "BLOCK_SAMPLES",
]
