"""Chapter 5's computation: the gyro model of every device against its datasheet and its measurements.

The notebook ``05_gyro_model`` stays thin by calling :func:`analyse_model`, which
returns a frozen :class:`ModelAnalysis`; its tables and sentences are views in
:mod:`imuchar_helpers.chapters.model_views`, and a plug-in's part (its runs only) is
the plug-in's (:mod:`imuchar_helpers.plugins`). The functions here
build the two parameter sets of each device (datasheet, measured:
:mod:`~imuchar_helpers.chapters.model.measured`), simulate them, run the same
Allan helpers on the simulations as on the data, and judge every noise term
recovered against the term put in (:mod:`~imuchar_helpers.chapters.model.simulation`);
the settings and conventions are :mod:`~imuchar_helpers.chapters.model.settings`,
the whole analysis :mod:`~imuchar_helpers.chapters.model.chapter`.

Conventions used throughout
---------------------------
* Allan deviations: overlapping, octave τ grid, Greenhall EDF with the noise
  type picked per τ (``noise_model="auto"``), bounds at :data:`CONFIDENCE`
  (95 %, two-sided). A measured record with jittered time steps is first put
  on a uniform grid with :func:`imuchar_helpers.analysis.allan.uniform_rate` (its
  default, ``"resample"``); a uniformly sampled one is used as it is (see
  :func:`measured_adev`).
* The measured set is the model the Allan chapter published (its metrics):
  every IEEE 952 term of :data:`MODEL_TERMS` and the Gauss-Markov processes of
  ``noise_model.gauss_markov``, the LSB its exports write
  (:func:`~imuchar_helpers.chapters.exports.export_resolution`) and, where that
  chapter was robust, the series it cleaned. Its ``gyroparams`` are written by
  the export's own function (:func:`measured_gyroparams`); a term left out is
  named with its reason (``DeviceModel.left_out``), and the simulated curve is
  checked against the published model's (:func:`published_agreement`).
* The round trip judges the three terms MATLAB's ``gyroparams`` carries: ARW
  (deg/√h), bias instability (deg/h) and rate random walk (deg/h/√h), in the
  metrics convention of the Allan chapter:
  ``{axis: {term: {"value", "lower", "upper", "method", "reason"}}}``.
* Round trip: a term passes when the value expected in the simulated record
  lies inside the recovered term's bounds. The expected ARW includes the white
  noise the output quantizer adds (see :func:`quantizer_arw_deg_rt_hr`); an
  absent term (0) passes when it is not detected. A term that is present but
  not resolved passes when the estimator's upper bound covers it, and is
  labelled as not resolved.

References
----------
IEEE Std 952-1997 Annex C; NIST SP 1065 sec. 5.3; B. Widrow and I. Kollár,
*Quantization Noise*, Cambridge University Press, 2008, ch. 4 and 5 (the
quantization error of a signal whose noise spans more than about one LSB is
white and uniform, variance LSB²/12).
"""

from imuchar_helpers.chapters.model.chapter import ModelAnalysis, analyse_model, gyroparams_equivalent
from imuchar_helpers.chapters.model.measured import (
                                                     UNIFORM_JITTER,
                                                     DeviceModel,
                                                     device_models,
                                                     measure_gyro_terms,
                                                     measured_adev,
                                                     measured_gyroparams,
                                                     measured_metrics,
)
from imuchar_helpers.chapters.model.settings import (
                                                     ADEV_NOISE_MODEL,
                                                     ADEV_TAUS,
                                                     ALLAN_METRICS,
                                                     CONFIDENCE,
                                                     ESTIMATORS,
                                                     MODEL_TERMS,
                                                     SOURCES,
                                                     TERMS,
                                                     ChapterSettings,
                                                     adev_of,
                                                     chapter_settings,
                                                     derived_seed,
)
from imuchar_helpers.chapters.model.simulation import (
                                                     AGREEMENT_MAX_SHARE_OF_RECORD,
                                                     Simulation,
                                                     expected_terms,
                                                     judge,
                                                     published_agreement,
                                                     quantizer_arw_deg_rt_hr,
                                                     round_trip_metrics,
                                                     round_trip_table,
                                                     simulate_and_recover,
                                                     simulate_sources,
)

__all__ = [
    "ADEV_NOISE_MODEL", "ADEV_TAUS", "AGREEMENT_MAX_SHARE_OF_RECORD", "ALLAN_METRICS", "CONFIDENCE", "ESTIMATORS",
    "MODEL_TERMS", "SOURCES", "TERMS", "UNIFORM_JITTER",
    "ChapterSettings", "DeviceModel", "ModelAnalysis", "Simulation",
    "adev_of", "analyse_model", "chapter_settings", "derived_seed", "device_models", "expected_terms",
    "gyroparams_equivalent", "judge", "measure_gyro_terms", "measured_adev", "measured_gyroparams", "measured_metrics",
    "published_agreement", "quantizer_arw_deg_rt_hr", "round_trip_metrics", "round_trip_table",
    "simulate_and_recover", "simulate_sources",
]
