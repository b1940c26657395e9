"""One selected noise model per channel: IEEE 952 terms plus Gauss-Markov processes, by GLS on the Allan variance.

:func:`fit_selected_model` fits every candidate (white noise N, any of Q, B, K, R and up to two Gauss-Markov
processes) by generalized least squares on ln AVAR with the full covariance of the overlapping estimates, selects
one by a likelihood-ratio criterion, and gives each term a mean-unbiased value with its 68 % interval, clipped to
the curve's model-free limits; :func:`overbound` inflates N, K and the Gauss-Markov σ just enough to bound the
measured curve. The estimator, its tuning history, its known limits and its references are in
``docs/methods/noise-model.md``.

Modules: ``results`` (the frozen results), ``covariance`` (the Allan estimates' covariance), ``problem`` (one
channel's fit), ``selection`` (candidates and scores), ``intervals`` (values and intervals), ``quality`` (fit
quality), ``limits`` (model-free limits and trust applied), ``fitting`` (:func:`fit_selected_model`), ``bounding``
(:func:`overbound`), ``views`` (sentences), ``methods`` (the report's methods note), ``white_region``
(:func:`fit_white_noise`: white noise alone where a short record's curve follows −½). The closed forms are in
:mod:`~imuchar_helpers.analysis.noise_shapes`, the LSB detection in :mod:`~imuchar_helpers.analysis.resolution`.
"""

from imuchar_helpers.analysis.noise_model.bounding import overbound
from imuchar_helpers.analysis.noise_model.covariance import EXACT_LAW_MAX_RATIO, N_RATIO_POWER
from imuchar_helpers.analysis.noise_model.fitting import fit_selected_model
from imuchar_helpers.analysis.noise_model.intervals import MEAN_CORRECTION_MAX_SD
from imuchar_helpers.analysis.noise_model.methods import REAL_PARTS_PATH, VALIDATION_PATH, methods_note
from imuchar_helpers.analysis.noise_model.problem import (
                                                          DISCREPANCY_CHI2_RATIO,
                                                          FIT_POINTS_PER_DECADE,
                                                          GM_TAU_C_MAX_SHARE,
                                                          GM_TAU_C_MIN_SHARE,
                                                          MIN_FIT_EDF,
)
from imuchar_helpers.analysis.noise_model.quality import ADEQUATE_P_VALUE, MISFIT_Z, residuals_on
from imuchar_helpers.analysis.noise_model.results import CandidateFit, FitQuality, NoiseModel, Overbound
from imuchar_helpers.analysis.noise_model.selection import RAMP_PENALTY, TAU_C_PENALTY, VARIANCE_PENALTY
from imuchar_helpers.analysis.noise_model.white_region import MIN_WHITE_POINTS, WhiteRegion, fit_white_noise
from imuchar_helpers.analysis.noise_shapes import ar1_white_level, gauss_markov_avar, precision_limit
from imuchar_helpers.analysis.resolution import NOISE_LSB_WARNING, Resolution, detect_resolution

__all__ = [
    "ADEQUATE_P_VALUE", "DISCREPANCY_CHI2_RATIO", "EXACT_LAW_MAX_RATIO", "FIT_POINTS_PER_DECADE", "GM_TAU_C_MAX_SHARE",
    "GM_TAU_C_MIN_SHARE", "MEAN_CORRECTION_MAX_SD", "MIN_FIT_EDF", "MIN_WHITE_POINTS", "MISFIT_Z", "NOISE_LSB_WARNING",
    "N_RATIO_POWER", "RAMP_PENALTY", "REAL_PARTS_PATH", "TAU_C_PENALTY", "VALIDATION_PATH", "VARIANCE_PENALTY",
    "CandidateFit", "FitQuality", "NoiseModel", "Overbound", "Resolution", "WhiteRegion",
    "ar1_white_level", "detect_resolution", "fit_selected_model", "fit_white_noise", "gauss_markov_avar",
    "methods_note", "overbound", "precision_limit", "residuals_on",
]
