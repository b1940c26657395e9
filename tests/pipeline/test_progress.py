"""Progress lines: written by a long step inside a kernel, echoed by the launcher, absent from the report."""

from __future__ import annotations

import os
import time

from imuchar_helpers import progress


def test_a_long_step_is_echoed_with_its_samples(tmp_path, monkeypatch, capsys):
    monkeypatch.setattr(progress, "MIN_SECONDS", 0.05)
    with progress.Echo(tmp_path / "p.log", "run-a/02_allan_variance", interval_s=0.05):
        assert os.environ[progress.PROGRESS_ENV] == str(tmp_path / "p.log")
        with progress.step("Allan deviation", samples=3_000_000):
            time.sleep(0.1)
        with progress.step("quick"):
            pass
        time.sleep(0.2)
    err = capsys.readouterr().err
    assert "run-a/02_allan_variance: Allan deviation, 3,000,000 samples in" in err and "M samples/s" in err
    assert "quick" not in err
    assert progress.PROGRESS_ENV not in os.environ and not (tmp_path / "p.log").exists()


def test_outside_a_build_nothing_is_written(monkeypatch, capsys):
    monkeypatch.delenv(progress.PROGRESS_ENV, raising=False)
    monkeypatch.setattr(progress, "MIN_SECONDS", 0.0)
    with progress.step("anything", samples=10):
        pass
    assert capsys.readouterr().err == ""
