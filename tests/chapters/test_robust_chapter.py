"""The Allan chapter's robust option: injected outliers of known count replaced once, and every table reads the
cleaned run.
"""

from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pytest

from imuchar_helpers.analysis.noise import flicker_noise, white_noise
from imuchar_helpers.chapters import allan as ar
from imuchar_helpers.io.layout import load_layout
from imuchar_helpers.io.reading import RunData, read_run

from conftest import ROOT, only_sensor
from helpers import ADIS16405_LAYOUT

FS = 20.0


def _spiky_run(n=72_000, seed=21):
    """A 1 h two-sensor device; gyro x holds 57 isolated outliers (runs of 1–3 samples) and accel z holds 9."""
    rng = np.random.default_rng(seed)
    columns = {}
    for axis in "xyz":
        columns[("imu", "gyro", axis)] = white_noise(n, FS, 0.2 / 60, rng=rng) + flicker_noise(n, FS, 6 / 3600,
                                                                                               rng=rng) + 0.01
        columns[("imu", "accel", axis)] = white_noise(n, FS, 1e-3, rng=rng) + (9.80665 if axis == "z" else 0.0)
    frame = pd.DataFrame(columns)
    frame.columns = pd.MultiIndex.from_tuples(frame.columns, names=["device", "sensor", "axis"])
    clean = frame.copy()
    injected = {}
    for column, count, size in ((("imu", "gyro", "x"), 40, 1.0), (("imu", "accel", "z"), 9, 0.2)):
        starts = np.sort(rng.choice(np.arange(100, n - 100, 50), count, replace=False))
        lengths = rng.choice([1, 1, 2, 3], count) if count == 40 else np.ones(count, dtype=int)
        where = np.concatenate([s + np.arange(k) for s, k in zip(starts, lengths)])
        frame.loc[where, column] = frame[column].to_numpy()[where] + size * rng.choice([-1, 1], where.size)
        injected[column] = where
    def run(channels):
        return RunData(source=ROOT / "none.csv", time_s=np.arange(n) / FS, channels=channels, sample_rate_hz=FS,
                       rate_source="test")
    return run(frame), run(clean), injected


def test_robust_replaces_every_injected_outlier_once_and_says_how_many():
    spiky, clean, injected = _spiky_run()
    total = sum(v.size for v in injected.values())
    cleaning = ar.clean_run(spiky, robust=True)
    assert cleaning.replaced == total == cleaning.beyond
    for column, where in injected.items():
        assert cleaning.reports[column].indices.tolist() == where.tolist()
        noise = clean.channels[column].to_numpy().std()
        cleaned = cleaning.data.channels[column].to_numpy()[where]
        assert np.all(np.abs(cleaned - clean.channels[column].to_numpy()[where]) < 6 * noise)
    table = cleaning.table()
    assert table.loc[("imu", "gyro", "x"), "replaced"] == injected[("imu", "gyro", "x")].size
    assert table["replaced"].sum() == total
    assert f"**{total:,} replaced**" in cleaning.sentence()
    assert cleaning.metrics()["replaced"] == total and cleaning.metrics()["threshold_sigma"] == 10.0
    json.dumps(cleaning.metrics())  # plain JSON for the metrics file
    # without the option the same samples are counted and the run is left as read
    left = ar.clean_run(spiky, robust=False)
    assert left.data is spiky and left.replaced == 0 and left.isolated == total


@pytest.mark.slow
def test_every_table_of_the_chapter_reads_the_cleaned_series():
    spiky, clean, injected = _spiky_run()
    cleaning = ar.clean_run(spiky, robust=True)
    analyses = ar.analyse_run(cleaning.data, taus="octave", cleaned=cleaning)
    reference = ar.analyse_run(only_sensor(clean, "gyro"), taus="octave")  # only its gyro curve is compared
    gyro = analyses[("imu", "gyro")]
    assert gyro.despiked and gyro.spikes[0].count == injected[("imu", "gyro", "x")].size
    metrics = ar.sensor_metrics(analyses)["devices"]["imu"]
    assert metrics["gyro"]["x"]["spikes"] == injected[("imu", "gyro",
                                                       "x")].size and metrics["accel"]["z"]["spikes"] == 9
    # the curve, the model, the std check, the sampling table and the exports' bias are those of the clean record
    np.testing.assert_allclose(gyro.result.adev[:, 0], reference[("imu", "gyro")].result.adev[:, 0], rtol=0.02)
    check = ar.std_arw_check(analyses, cleaning.data)
    raw = ar.std_arw_check(ar.analyse_run(only_sensor(spiky, "gyro"), taus="octave"), spiky)  # it reads gyros only
    want = clean.values("imu", "gyro")[:, 0].std(ddof=1)
    assert check.loc[0, "std [deg/s]"] == pytest.approx(want, rel=0.02)
    assert raw.loc[0, "std [deg/s]"] > 1.5 * want  # what the raw series would have shown
    effect = ar.sampling_effect(cleaning.data.time_s, cleaning.data.values("imu", "gyro"))
    np.testing.assert_allclose(effect["index"], ar.sampling_effect(clean.time_s, clean.values("imu", "gyro"))["index"],
                               rtol=0.05)
    # the notebook hands the cleaned run to every later cell: the raw one is read only to clean it
    cells = json.loads((ROOT / "notebooks/02_allan_variance.ipynb").read_text())["cells"]
    code = ["".join(c["source"]) for c in cells if c["cell_type"] == "code"]
    assert sum(text.count("ctx.data") for text in code) == 1
    assert "cleaning = ar.clean_run(ctx.data, robust=robust)" in code[1]
    assert "run = cleaning.data" in code[1] and "cleaned=cleaning" in "".join(code)


@pytest.mark.slow
def test_real_records_outliers(shared_data, tmp_path):
    """The ADIS16405 (Gaussian, quantized) has none; the phone's only ones are the excursions of its first minutes."""
    layout = tmp_path / "adis.toml"
    layout.write_text(ADIS16405_LAYOUT)
    adis = read_run(shared_data / "adis16405_replicates/adis16405_imu3_100Hz.csv.gz", load_layout(layout))
    cleaning = ar.clean_run(adis, robust=True)
    assert cleaning.beyond == 0 and cleaning.data is adis
    phone = read_run(ROOT / "data/real/samsung_galaxy_s5_static_10Hz.csv.gz",
                     load_layout(ROOT / "data/layouts/samsung_s5.toml"))
    found = ar.clean_run(phone, robust=True)
    assert found.replaced == found.isolated
    assert all(r.indices.size == 0 or r.indices.max() < 300 * 10 for r in found.reports.values())
    y = found.reports[("phone", "gyro", "y")]
    assert y.beyond > 100 and y.excursions >= 5  # the phone set down and settling: steps of level, left in


def test_the_gyro_model_chapter_reads_the_series_the_allan_chapter_cleaned():
    from types import SimpleNamespace

    from imuchar_helpers.chapters import model as mr

    spiky, _, injected = _spiky_run()
    cleaned = ar.clean_run(spiky, robust=True).data
    ctx = SimpleNamespace(data=spiky, run=SimpleNamespace(datasheets={}))
    settings = mr.chapter_settings(spiky, "all", 0.0, 0.0, 3, "fit")
    (robust,) = mr.device_models(ctx, settings, {"allan": {"robust": True, "sampling": "index"}})
    (plain,) = mr.device_models(ctx, settings, {"allan": {"robust": False, "sampling": "index"}})
    np.testing.assert_allclose(robust.bias_deg_s, cleaned.values("imu", "gyro").mean(axis=0), rtol=1e-12)
    reference = mr.measured_adev(cleaned.time_s, cleaned.values("imu", "gyro"), FS, sampling="index")[0]
    np.testing.assert_allclose(robust.adev.adev, reference.adev, rtol=1e-12)
    assert plain.adev.adev[0, 0] > 1.5 * robust.adev.adev[0, 0]  # the raw record's outliers dominate its first τ
