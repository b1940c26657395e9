"""`make quick`: a guessed layout and a one-run manifest of the static chapters the record's length allows."""

from __future__ import annotations

import numpy as np
import pytest

from imuchar_helpers.chapters.quick import chapters_for, prepare, run_id_for
from imuchar_helpers.errors import ImucharError
from imuchar_helpers.io.layout import load_layout
from imuchar_helpers.io.manifest import load_manifest
from imuchar_helpers.io.recording import read_recording


def _csv(path, seconds, fs=50.0, header="t_s,gx,gy,gz,ax,ay,az"):
    rng = np.random.default_rng(0)
    n = int(seconds * fs)
    t = np.arange(n) / fs
    gyro = np.radians(0.1) + np.radians(0.05) * rng.standard_normal((n, 3))
    accel = np.array([0.0, 0.0, 9.81]) + 0.01 * rng.standard_normal((n, 3))
    rows = np.column_stack([t, gyro, accel]) if header.startswith("t") else np.column_stack([gyro, accel])
    path.write_text((header + "\n" if header else "")
                    + "\n".join(",".join(f"{v:.7g}" for v in row) for row in rows) + "\n")
    return path


def test_chapters_follow_the_length():
    # a short record's chapter 2: N only
    assert chapters_for(56.2, has_gyro=True) == ["01_static_bias", "02_allan_variance"]
    assert chapters_for(20.0, has_gyro=True) == ["01_static_bias"]
    # a log cut to its still part: chapter 1 on every still span, chapters 2 and 5 on the longest alone
    assert chapters_for(700.0, has_gyro=True, longest_s=400.0) == ["01_static_bias", "02_allan_variance"]
    assert chapters_for(1.8, has_gyro=True, longest_s=0.0) == ["01_static_bias"]
    assert chapters_for(700.0, has_gyro=True) == ["01_static_bias", "02_allan_variance", "05_gyro_model"]
    assert chapters_for(700.0, has_gyro=False) == ["01_static_bias", "02_allan_variance"]
    assert chapters_for(0.5, has_gyro=True) == []


def test_prepare_writes_a_layout_and_a_manifest_that_load(tmp_path):
    folder = tmp_path / "my data's \"folder\" $HOME"
    folder.mkdir()
    csv = _csv(folder / "bench run.csv", 30.0)
    lines = []
    manifest = prepare(csv, tmp_path / "quick", echo=lines.append)
    (run,) = load_manifest(manifest)
    assert run.id == "bench_run" and run.csv == csv.resolve() and run.chapters == ("01_static_bias",)
    layout = load_layout(run.layout)
    assert layout.devices["imu"]["gyro"].columns == ("gx", "gy", "gz")
    assert len(read_recording(run.csv, layout)) == 1500
    printed = "\n".join(lines)
    assert "[devices.imu.gyro]" in printed and "guess: time: column" in printed and "chapters 01_static_bias" in printed


def test_no_time_column_stops_and_asks_for_the_rate(tmp_path):
    csv = _csv(tmp_path / "six.csv", 20.0, header="")
    with pytest.raises(ImucharError, match=r"no time column.*RATE=<Hz>"):
        prepare(csv, tmp_path / "quick", echo=lambda line: None)
    assert not (tmp_path / "quick" / "runs.toml").exists()
    manifest = prepare(csv, tmp_path / "quick", rate_hz=50.0, echo=lambda line: None)
    (run,) = load_manifest(manifest)
    assert load_layout(run.layout).sample_rate_hz == 50.0


def test_too_short_a_record(tmp_path):
    csv = _csv(tmp_path / "blip.csv", 0.4)
    with pytest.raises(ImucharError, match=r"lasts 0.38 s; the static chapters need at least 1 s"):
        prepare(csv, tmp_path / "quick", echo=lambda line: None)


def test_run_ids_are_plain_folder_names(tmp_path):
    assert run_id_for(tmp_path / "a b;c.csv.gz") == "a_b_c"
    assert run_id_for(tmp_path / ".hidden.bag") == "hidden"


@pytest.mark.slow
def test_make_new_layout_takes_any_file_name(tmp_path):
    import subprocess
    import tomllib

    from conftest import ROOT

    csv = _csv(tmp_path / '-odd "name" `touch pwned` $(id).csv', 5.0, header="")
    result = subprocess.run(["make", "--no-print-directory", "-C", str(ROOT), "new-layout", f"FILE={csv}", "RATE=50"],
                            capture_output=True, text=True)
    assert result.returncode == 0, result.stderr
    layout = tomllib.loads(result.stdout)
    assert layout["layout"]["sample_rate_hz"] == 50 and layout["devices"]["imu"]["gyro"]["columns"] == [1, 2, 3]
    assert not (ROOT / "pwned").exists() and not (tmp_path / "pwned").exists()
    usage = subprocess.run(["make", "--no-print-directory", "-C", str(ROOT), "new-layout"], capture_output=True,
                           text=True)
    assert usage.returncode != 0 and "usage: make new-layout FILE=" in usage.stdout
