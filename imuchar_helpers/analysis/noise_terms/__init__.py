r"""IEEE Std 952 noise terms read from an Allan deviation curve.

The model (IEEE Std 952-1997 Annex C, eq. C.2 and Table C.1) adds five
independent processes in variance:

.. math::

    \sigma^2(\tau) = \frac{3Q^2}{\tau^2} + \frac{N^2}{\tau}
        + \frac{2\ln 2}{\pi} B^2 + \frac{K^2\tau}{3} + \frac{R^2\tau^2}{2}

========  ======================  ==========  ======================  =====================
symbol    process                 σ slope     read off at             raw unit (rate U)
========  ======================  ==========  ======================  =====================
Q         quantization            −1          line value at τ = √3 s  U·s   (deg)
N         angle / velocity RW     −½          line value at τ = 1 s   U·√s  (deg/√s)
B         bias instability        0           flat minimum / 0.6643   U     (deg/s)
K         rate / accel. RW        +½          line value at τ = 3 s   U/√s  (deg/s/√s)
R         rate ramp               +1          line value at τ = √2 s  U/s   (deg/s²)
========  ======================  ==========  ======================  =====================

Two estimators are given, as the field uses both:

* :func:`slope_method` — the slope-line reading of IEEE 952 Annex C and of
  MathWorks' example "Inertial Sensor Noise Analysis Using Allan Variance";
* :func:`fit_noise_model` — weighted non-negative least squares of the model
  to the Allan variance, as nmayorov/allan-variance does.

Both return a :class:`~imuchar_helpers.terms.TermSet` of the raw coefficients in the rate's unit
(:func:`report_terms` gives them in report units), every term with confidence bounds, and a term the curve does not
show (no region of the right slope, or a fitted contribution that never
dominates) is returned as *not resolved*: ``value`` None, a reason, and where
the data allow it an upper bound. Because the five processes add in variance,
every term's own curve lies below the measured one, so for instance
``K ≤ min_τ σ_upper(τ)·√(3/τ)``; that is the upper bound given for an
unresolved K (and likewise for the other terms), with each point's bound
taken at a Bonferroni-corrected level so that the minimum over τ holds at the
stated confidence.

Both apply the model only where it can hold: by default (``tau_range_s="auto"``)
a leading hump of the curve, the mark of an internal filter (the model curve is
convex in log-log and cannot rise and then fall), is left out and said so in
each term's ``method`` (see :func:`analysis_range`).

Bounds are only as honest as the EDF behind the ADEV bounds: compute the
Allan deviation with ``noise_model="auto"`` so that the long-τ (flicker,
random-walk) region is not given the degrees of freedom of white noise.

Measured behaviour (synthetic records from :mod:`imuchar_helpers.analysis.noise`,
20 Hz): on 60 white-noise-only records no B, K, Q or R was ever reported as
resolved by either method; on 30 four-hour white + flicker + random-walk
records the fit's 68 % intervals held N and B in 63 % and 60 % of cases with
errors of about 1 %, while the slope method's N and B were biased up by 7 %
and 4 % where the regions overlap (its bounds are those of the reading, see
:func:`slope_method`).
"""

from imuchar_helpers.analysis.noise_terms.definitions import (
                                                              BIAS_INSTABILITY_FACTOR,
                                                              NO_VALUE,
                                                              SHAPES,
                                                              TERM_NAMES,
                                                              UNIT_SYSTEMS,
                                                              one_channel,
                                                              report_json,
                                                              report_term,
                                                              report_terms,
                                                              sensor_kind,
                                                              subset,
                                                              unit_system,
                                                              verdict,
)
from imuchar_helpers.analysis.noise_terms.ranges import (
                                                              OUTPUT_CHAIN_SLOPE_TOLERANCE,
                                                              OUTPUT_CHAIN_SPAN_DECADES,
                                                              analysis_range,
)
from imuchar_helpers.analysis.noise_terms.slope_line import slope_method
from imuchar_helpers.analysis.noise_terms.slopes import (
                                                              SLOPE_SE_MAX,
                                                              SLOPE_TOLERANCE,
                                                              SLOPE_WINDOW_DECADES,
                                                              local_slopes,
)
from imuchar_helpers.analysis.noise_terms.weighted_fit import (
                                                              FIT_SD_INFLATION,
                                                              FIT_SIGNIFICANCE_SIGMA,
                                                              fit_noise_model,
                                                              model_adev,
                                                              term_adev,
)

__all__ = [
    "BIAS_INSTABILITY_FACTOR", "FIT_SD_INFLATION", "FIT_SIGNIFICANCE_SIGMA", "NO_VALUE", "OUTPUT_CHAIN_SLOPE_TOLERANCE",
    "OUTPUT_CHAIN_SPAN_DECADES", "SHAPES", "SLOPE_SE_MAX", "SLOPE_TOLERANCE", "SLOPE_WINDOW_DECADES", "TERM_NAMES",
    "UNIT_SYSTEMS", "analysis_range", "fit_noise_model", "local_slopes", "model_adev", "one_channel", "report_json",
    "report_term", "report_terms", "sensor_kind", "slope_method", "subset", "term_adev", "unit_system", "verdict",
]
