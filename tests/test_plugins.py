"""The plug-in hook: a manifest key turns a plug-in on per run, and device-neutral code reaches it only here."""

from __future__ import annotations

from types import SimpleNamespace

import pytest

from imuchar_helpers import plugins
from imuchar_helpers.errors import ImucharError


def test_a_run_turns_a_plugin_on_by_its_manifest_key():
    on, off = SimpleNamespace(thesis=True), SimpleNamespace(thesis=False)
    assert plugins.enabled(on) == ("thesis",) and plugins.enabled(off) == () and plugins.enabled(object()) == ()
    assert plugins.runs_of([off, on], "thesis") == [on]
    assert plugins.chapter_note(off, "thesis", "01_static_bias", "table1") is None
    assert "Table 1" in plugins.chapter_note(on, "thesis", "01_static_bias", "table1")
    assert plugins.chapter_note(on, "thesis", "01_static_bias", "no such key") == ""
    assert plugins.synthetic_note(off) is None and "SYNTHETIC" in plugins.synthetic_note(on)
    assert plugins.front_page_intro([off]) is None and "Young" in plugins.front_page_intro([off, on])
    assert plugins.front_page_sections([off], lambda run: None) == []


def test_the_figures_keep_the_plugins_device_colours():
    from imuchar_helpers.plotting.common import device_color

    assert device_color("sbg", 0) == "#d62728" and device_color("epson", 3) == "#1f77b4"
    assert device_color("phone") == "#2ca02c"


def test_an_unknown_plugin_is_an_error():
    with pytest.raises(ImucharError, match="no plug-in named 'nope'; the plug-ins are thesis"):
        plugins.load("nope")


def test_every_registered_plugin_offers_the_hook():
    for name in plugins.REGISTRY:
        module = plugins.load(name)
        for attribute in ("SYNTHETIC_NOTE", "FRONT_PAGE_INTRO", "DEVICE_COLORS", "chapter_note", "front_page_section"):
            assert hasattr(module, attribute), (name, attribute)
