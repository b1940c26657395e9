"""Plug-ins: the parts of a report that belong to one published reference, switched on per run by a manifest key.

A run turns a plug-in on with its key in the manifest (``<key> = true``, read by :mod:`imuchar_helpers.io.manifest`);
:data:`REGISTRY` maps the key to the module that implements it. Device-neutral code never imports a plug-in: it
calls the functions here, which load the module with :mod:`importlib` only for the runs that turn it on, so a
report of a user's own runs never loads one.

A plug-in module offers the names of :class:`Plugin`:

* ``chapter_note(chapter, key)``: a chapter's Markdown text ``key`` ("" when it has none), which
  :meth:`imuchar_helpers.chapters.context.ChapterContext.plugin_part` shows above the plug-in's part of a chapter;
* ``SYNTHETIC_NOTE``: the SYNTHETIC label of a chapter's banner for its runs;
* ``FRONT_PAGE_INTRO``: the front page's opening sentence (HTML) when a run of the manifest turns it on;
* ``DEVICE_COLORS``: its devices' colours in every figure (device id -> colour);
* ``METRICS_SCHEMA``: the top-level metrics keys its parts write, each with its JSON Schema (added to the contract of
  :mod:`imuchar_helpers.metrics`, so device-neutral code never names them);
* ``front_page_section(runs, metrics_of)``: its section of the front page from its runs' metrics
  (:class:`FrontPageSection`), ``metrics_of(run)`` being the front page's reader of a run's checked metrics.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass
from typing import Any, Protocol

from imuchar_helpers.errors import ImucharError

#: Manifest key -> the module of the plug-in it turns on.
REGISTRY: dict[str, str] = {"thesis": "imuchar_helpers.thesis"}


@dataclass(frozen=True)
class FrontPageSection:
    """A plug-in's section of the front page: HTML before and after one table, rendered as the page's other tables.

    Attributes
    ----------
    before : str
        HTML ahead of the table (its heading, paragraph and any opening tags).
    table : pandas.DataFrame
        The table, written by the front page's table writer (an empty one shows nothing).
    after : str
        HTML after the table (closing tags and any list).
    """

    before: str
    table: Any
    after: str


class Plugin(Protocol):
    """What a plug-in module offers (see the module docstring)."""

    SYNTHETIC_NOTE: str
    FRONT_PAGE_INTRO: str
    DEVICE_COLORS: dict[str, str]
    METRICS_SCHEMA: dict[str, dict]

    def chapter_note(self, chapter: str, key: str) -> str:
        """Chapter ``chapter``'s text ``key`` (Markdown), "" when it has none."""

    def front_page_section(self, runs: Sequence, metrics_of: Callable) -> FrontPageSection | None:
        """The plug-in's front-page section from its runs (those of the manifest that turn it on)."""


def load(name: str) -> Plugin:
    """The plug-in module of manifest key ``name``.

    Raises
    ------
    ImucharError
        When ``name`` is not a key of :data:`REGISTRY`.
    """
    if name not in REGISTRY:
        raise ImucharError(f"no plug-in named {name!r}; the plug-ins are {', '.join(sorted(REGISTRY))}")
    return importlib.import_module(REGISTRY[name])


def enabled(run) -> tuple[str, ...]:
    """The plug-ins a run turns on (its manifest flags set true), in :data:`REGISTRY` order."""
    return tuple(name for name in REGISTRY if getattr(run, name, False))


def runs_of(runs: Iterable, name: str) -> list:
    """The runs that turn plug-in ``name`` on, in their order."""
    return [run for run in runs if name in enabled(run)]


def chapter_note(run, name: str, chapter: str, key: str) -> str | None:
    """Plug-in ``name``'s text ``key`` of ``chapter`` for ``run`` ("" when it has none); None when the run does not turn
    the plug-in on (nothing of it is shown or computed then).
    """
    plugin = load(name)  # an unknown name is an error on every run
    return plugin.chapter_note(chapter, key) if name in enabled(run) else None


def synthetic_note(run) -> str | None:
    """The SYNTHETIC label of the first plug-in the run turns on, else None (the banner's own label)."""
    return next((load(name).SYNTHETIC_NOTE for name in enabled(run)), None)


def device_colors() -> dict[str, str]:
    """Every registered plug-in's device colours (device id -> colour), so a device has one colour in every figure."""
    return {device: color for name in REGISTRY for device, color in load(name).DEVICE_COLORS.items()}


def metrics_schemas() -> dict[str, dict]:
    """Every registered plug-in's top-level metrics keys, each with its JSON Schema (key -> schema)."""
    return {key: schema for name in REGISTRY for key, schema in load(name).METRICS_SCHEMA.items()}


def front_page_intro(runs: Sequence) -> str | None:
    """The front page's opening sentence of the first plug-in a run of the manifest turns on, else None."""
    return next((load(name).FRONT_PAGE_INTRO for name in REGISTRY if runs_of(runs, name)), None)


def front_page_sections(runs: Sequence, metrics_of: Callable) -> list[FrontPageSection]:
    """The front-page section of every plug-in a run of the manifest turns on, in :data:`REGISTRY` order."""
    sections = []
    for name in REGISTRY:
        mine = runs_of(runs, name)
        section = load(name).front_page_section(mine, metrics_of) if mine else None
        if section is not None:
            sections.append(section)
    return sections
