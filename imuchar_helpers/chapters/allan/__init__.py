"""The Allan chapter: one analysis per device and sensor, then tables, sentences and exports as views of it.

Keeps ``notebooks/02_allan_variance.ipynb`` thin: the notebook calls
:func:`analyse_run` once and shows the tables and sentences these functions
build from the frozen :class:`SensorAllan` results.

What is published: per axis the **selected noise model**
(:func:`imuchar_helpers.analysis.noise_model.fit_selected_model`), converted
to IEEE 952 report units under the legacy metrics keys (``arw_deg_rt_hr``,
``bias_instability_deg_hr``, ...). The slope-line method stays as IEEE 952's
graphical cross-check under ``slope``; where the two disagree beyond their
bounds a sentence says so (:func:`disagreements`). Every function iterates
over the axes present in the data, so one- and two-axis sensors work as
three-axis ones do.

The modules, by role: :mod:`~.analysis` (the computation, :class:`SensorAllan`), :mod:`~.terms` (the published
terms and their metrics.json entries), :mod:`~.checks` (fit, disagreements, distrust), :mod:`~.views` (tables and
sentences), :mod:`~.figures` (the figures), :mod:`~.exports` (the export files), :mod:`~.datasheets` (the run's
datasheets, read once), :mod:`~.names` (units and words they share).
"""

from imuchar_helpers.chapters.allan.analysis import (
                                                     SensorAllan,
                                                     analyse_run,
                                                     analyse_sensor,
                                                     axes_of,
                                                     on_stated_rate,
                                                     record_s,
                                                     results_by_device,
                                                     sampling_effect,
                                                     stated_rate,
                                                     terms_by_device,
)
from imuchar_helpers.chapters.allan.checks import (
                                                     DISAGREE_MIN_RELATIVE,
                                                     DISAGREE_Z,
                                                     cell_text,
                                                     disagreements,
                                                     distrust,
                                                     fit_words,
                                                     tau_ranges_text,
                                                     values_differ,
)
from imuchar_helpers.chapters.allan.datasheets import load_datasheets
from imuchar_helpers.chapters.allan.exports import device_exports, export_header
from imuchar_helpers.chapters.allan.figures import show_allan, show_noise_models
from imuchar_helpers.chapters.allan.names import PLOT_UNIT, RATE_UNIT, SENSOR_WORD, TERM_WORD, TERMS, UNITS
from imuchar_helpers.chapters.allan.terms import (
                                                     dominant_symbols,
                                                     inflation_text,
                                                     model_name,
                                                     overbound_terms,
                                                     publish_reason,
                                                     selected_terms,
                                                     sensor_metrics,
                                                     slope_published,
)
from imuchar_helpers.chapters.allan.views import (
                                                     DATASHEET_FIELDS,
                                                     OVERBOUND_NOTE,
                                                     adequacy_notes,
                                                     coverage_markdown,
                                                     datasheet_table,
                                                     disagreement_markdown,
                                                     model_table,
                                                     overbound_table,
                                                     publish_notes,
                                                     resolution_table,
                                                     slope_table,
                                                     std_arw_check,
                                                     summary_markdown,
                                                     terms_table,
                                                     unresolved_reasons,
                                                     warnings_markdown,
)
from imuchar_helpers.chapters.cleaning import CleanedRun, clean_run  # the notebook's one cleaning of the run

__all__ = [
    "DATASHEET_FIELDS", "DISAGREE_MIN_RELATIVE", "DISAGREE_Z", "OVERBOUND_NOTE", "PLOT_UNIT", "RATE_UNIT",
    "SENSOR_WORD", "TERMS", "TERM_WORD", "UNITS", "CleanedRun", "SensorAllan", "adequacy_notes",
    "analyse_run", "analyse_sensor", "axes_of", "cell_text", "clean_run", "coverage_markdown", "datasheet_table",
    "device_exports", "disagreement_markdown", "disagreements", "distrust", "dominant_symbols", "export_header",
    "fit_words", "inflation_text", "model_name", "model_table", "on_stated_rate", "overbound_table", "overbound_terms",
    "publish_notes", "publish_reason", "record_s", "resolution_table", "results_by_device", "sampling_effect",
    "selected_terms", "sensor_metrics", "slope_published", "slope_table", "stated_rate", "std_arw_check",
    "summary_markdown", "tau_ranges_text", "terms_by_device", "terms_table", "unresolved_reasons", "values_differ",
    "warnings_markdown",
    "load_datasheets", "show_allan", "show_noise_models",
]
