"""A chapter's numbers are the same (1e-12) whether the run is read from its CSV or from the read-once cache."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from imuchar_helpers.analysis.allan import allan_deviation, uniform_rate
from imuchar_helpers.analysis.quality import spike_table
from imuchar_helpers.analysis.statistics import bias_std_table
from imuchar_helpers.analysis.timing import timing_diagnostics
from imuchar_helpers.chapters.context import load_chapter_run

ROOT = Path(__file__).resolve().parents[2]


def _numbers(frame: pd.DataFrame) -> np.ndarray:
    return frame.select_dtypes("number").to_numpy(dtype=float)


@pytest.mark.parametrize("run_id", ["samsung-s5-static", "replica-static"])
@pytest.mark.slow
def test_chapter_numbers_from_the_cache_equal_those_from_the_csv(tmp_path, monkeypatch, run_id):
    monkeypatch.delenv("IMUCHAR_CACHE", raising=False)
    manifest = ROOT / "data/runs.toml"
    if run_id.startswith("replica") and not (ROOT / "data/replica/static.csv").is_file():
        pytest.skip("the synthetic replica is not generated (make data)")
    _, _, fresh, fresh_warnings = load_chapter_run(manifest, run_id, "02_allan_variance")
    _, _, cached, cached_warnings = load_chapter_run(manifest, run_id, "02_allan_variance", cache_dir=tmp_path)
    _, _, again, _ = load_chapter_run(manifest, run_id, "02_allan_variance", cache_dir=tmp_path)
    assert fresh_warnings == cached_warnings
    assert timing_diagnostics(fresh.time_s) == timing_diagnostics(again.time_s)
    for function in (bias_std_table, spike_table):
        np.testing.assert_allclose(_numbers(function(again.channels)), _numbers(function(fresh.channels)), rtol=1e-12,
                                   atol=0)
    device = fresh.devices[0]
    # the Allan chapter's curve as analyse_sensor computes it (its noise-model fits do not read the run again)
    a, b = (allan_deviation(*uniform_rate(run.time_s, run.values(device, "gyro"), method="index"), taus="octave",
                            noise_model="auto") for run in (fresh, again))
    np.testing.assert_allclose(b.adev, a.adev, rtol=1e-12, atol=0)
