"""The golden snapshot's comparison: published values tight, the noise model's diagnostics at their conditioning.

Runs on the committed snapshot alone (no build), so it is fast; the comparison with a fresh
build is ``tests/test_metrics.py::test_the_replica_static_run_matches_its_golden_snapshot``.
"""

from __future__ import annotations

import copy
import json

from golden import GOLDEN, RTOL, RTOL_DIAGNOSTIC, differences


def _first(document: dict, key: str):
    """The first axis metrics in the snapshot that hold ``key`` under their noise model, and that axis' path."""
    for device, sensors in document["devices"].items():
        for sensor, axes in sensors.items():
            for axis, metrics in axes.items():
                if isinstance(metrics, dict) and key in metrics.get("noise_model", {}):
                    return metrics
    raise AssertionError(f"no noise model with {key!r} in {GOLDEN}")


def test_a_published_value_moved_beyond_rtol_is_a_difference():
    want = json.loads(GOLDEN.read_text())
    got = copy.deepcopy(want)
    term = next(t for t in _first(got, "terms")["noise_model"]["terms"].values() if t.get("value"))
    term["value"] *= 1 + 10 * RTOL
    assert len(differences(got, want)) == 1
    term["value"] = term["value"] / (1 + 10 * RTOL) * (1 + RTOL / 10)
    assert differences(got, want) == []


def test_a_candidates_chi2_is_compared_at_the_diagnostic_tolerance():
    want = json.loads(GOLDEN.read_text())
    got = copy.deepcopy(want)
    candidate = _first(got, "candidates")["noise_model"]["candidates"][0]
    candidate["chi2"] *= 1 + 1.6e-5  # what two CPUs gave for one candidate: not a difference
    assert differences(got, want) == []
    candidate["chi2"] *= 1 + 10 * RTOL_DIAGNOSTIC  # a change of the model: a difference
    assert len(differences(got, want)) == 1


def test_selections_and_names_are_compared_exactly():
    want = json.loads(GOLDEN.read_text())
    got = copy.deepcopy(want)
    candidate = _first(got, "candidates")["noise_model"]["candidates"][0]
    candidate["selected"] = not candidate["selected"]
    assert len(differences(got, want)) == 1
