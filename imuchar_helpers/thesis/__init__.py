"""The thesis as a plug-in: K. H. Young (2015), *Characterization Tests of IMUs for Small Satellite Implementation*.

Everything that belongs to the thesis lives here, and nothing device-neutral imports it: a run of the manifest
with ``thesis = true`` turns it on, and the chapters and the front page reach it through
:mod:`imuchar_helpers.plugins` (this module is the plug-in's face: :class:`imuchar_helpers.plugins.Plugin`).

* :mod:`~imuchar_helpers.thesis.published`: the thesis's printed tables, as data (``thesis/data/published.toml``);
* :mod:`~imuchar_helpers.thesis.replica`: the SYNTHETIC replica of its testbed recordings (``make data``);
* :mod:`~imuchar_helpers.thesis.notes`: its text in each chapter; :mod:`~imuchar_helpers.thesis.errata`: its errors;
* per chapter, its comparisons: :mod:`~imuchar_helpers.thesis.static` (Table 1), :mod:`~imuchar_helpers.thesis.allan`
  (Table 2), :mod:`~imuchar_helpers.thesis.vibration` (Tables 3 and 4, row ranges, constant step),
  :mod:`~imuchar_helpers.thesis.model` and :mod:`~imuchar_helpers.thesis.mean` (its Simulink run and its mean);
* :mod:`~imuchar_helpers.thesis.front_page`: its section of the front page.
"""

from __future__ import annotations

from imuchar_helpers.thesis.front_page import FRONT_PAGE_INTRO, front_page_section
from imuchar_helpers.thesis.notes import SYNTHETIC_NOTE
from imuchar_helpers.thesis.notes import note as chapter_note
from imuchar_helpers.thesis.published import DEVICE_COLORS

__all__ = ["DEVICE_COLORS", "FRONT_PAGE_INTRO", "METRICS_SCHEMA", "SYNTHETIC_NOTE", "chapter_note",
           "front_page_section"]

#: The top-level metrics keys the plug-in's parts write (chapter 5's replication of its Simulink run), with their
#: JSON Schema: :mod:`imuchar_helpers.metrics` adds them to the contract.
METRICS_SCHEMA = {"thesis_replication": {"description": "chapter 5: the replication of the thesis's Simulink run",
                                         "type": "object"}}
