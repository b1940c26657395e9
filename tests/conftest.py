"""Shared fixtures: the project root, the read-only reference data, and small CSV runs with known answers."""

from __future__ import annotations

import dataclasses
import textwrap
from pathlib import Path

import numpy as np
import pytest

from helpers import imu_layout, sensors_toml  # noqa: F401  (the tests import them from here)

ROOT = Path(__file__).resolve().parents[1]
SHARED_DATA = ROOT.parent / "shared" / "data"


@pytest.fixture
def shared_data() -> Path:
    """``../shared/data`` beside the project; tests that need it skip cleanly where it is absent."""
    if not SHARED_DATA.is_dir():
        pytest.skip(f"reference data not found at {SHARED_DATA}")
    return SHARED_DATA


def read_adis16405(unit: int, columns: tuple) -> np.ndarray:
    """Columns of a real ADIS16405 unit's record in ``../shared/data/adis16405_replicates`` (gyro deg/s at 1–3,
    accelerometer g at 4–6), as read there; the test skips where the record is absent.
    """
    import gzip

    path = SHARED_DATA / "adis16405_replicates" / f"adis16405_imu{unit}_100Hz.csv.gz"
    if not path.exists():
        pytest.skip(f"{path} is absent (real ADIS16405 record, read from ../shared/data only)")
    with gzip.open(path, "rt") as f:
        return np.loadtxt(f, delimiter=",", comments="#", skiprows=2, usecols=columns, ndmin=2)


@pytest.fixture(scope="session")
def samsung_gyro_rad_s() -> np.ndarray:
    """The real phone record's measured gyro (x, y, z), rad/s, read from the project's copy through its layout."""
    from imuchar_helpers.io.layout import load_layout
    from imuchar_helpers.io.reading import read_run

    run = read_run(ROOT / "data/real/samsung_galaxy_s5_static_10Hz.csv.gz",
                   load_layout(ROOT / "data/layouts/samsung_s5.toml"))
    return np.radians(run.values("phone", "gyro"))


def only_sensor(data, sensor: str):
    """``data`` (a :class:`~imuchar_helpers.io.reading.RunData`) with the channels of one sensor kind only.

    For tests that check one sensor's analysis: every sensor analysed costs a noise-model fit per axis.
    """
    keep = data.channels.columns.get_level_values("sensor") == sensor
    return dataclasses.replace(data, channels=data.channels.loc[:, keep])


@pytest.fixture(scope="session")
def phone_chapters(tmp_path_factory):
    """Chapters of the real phone run (``samsung-s5-static`` of ``data/runs.toml``), each executed once per session.

    ``phone_chapters("02_allan_variance", "05_gyro_model")`` executes, in the order given, those not executed yet
    (as ``make report`` runs them, one ``run_chapter`` each) into one temporary OUT, and returns the run's folder
    there. Several tests read the same 6 h record's chapters; each chapter starts a kernel and costs minutes.
    """
    from imuchar_helpers.pipeline.execute import run_chapter

    out = tmp_path_factory.mktemp("phone") / "reports"
    done: dict[str, bool] = {}

    def build(*chapters: str) -> Path:
        for chapter in chapters:
            if chapter not in done:
                done[chapter] = run_chapter(ROOT / "data" / "runs.toml", out, "samsung-s5-static", chapter)
            assert done[chapter], f"{chapter} of samsung-s5-static failed; see {out / '.build' / 'logs'}"
        return out / "samsung-s5-static"

    return build


#: The layout of :func:`write_simple_csv`'s runs: time in ms, gyro in rad/s, accelerometer in g.
SIMPLE_LAYOUT = imu_layout(name="simple")


@pytest.fixture
def simple_layout(tmp_path) -> Path:
    path = tmp_path / "simple.toml"
    path.write_text(textwrap.dedent(SIMPLE_LAYOUT))
    return path


def write_simple_csv(path: Path, n: int = 400, *, seed: int = 1, fs: float = 20.0) -> dict[str, np.ndarray]:
    """A CSV in the simple layout with known values; returns the columns written (file units)."""
    rng = np.random.default_rng(seed)
    t_ms = np.arange(n) * 1000.0 / fs + 500.0
    cols = {
        "t_ms": t_ms,
        "gx": 0.001 + 0.0002 * rng.standard_normal(n),
        "gy": -0.002 + 0.0003 * rng.standard_normal(n),
        "gz": 0.0005 + 0.0001 * rng.standard_normal(n),
        "ax": 0.01 + 0.001 * rng.standard_normal(n),
        "ay": -0.02 + 0.001 * rng.standard_normal(n),
        "az": 1.0 + 0.002 * rng.standard_normal(n),
    }
    names = list(cols)
    lines = [",".join(names)] + [",".join(repr(float(cols[k][i])) for k in names) for i in range(n)]
    path.write_text("\n".join(lines) + "\n")
    return cols


@pytest.fixture
def simple_run(tmp_path, simple_layout):
    """(csv path, layout path, columns) for a 400-sample run at 20 Hz."""
    csv = tmp_path / "run.csv"
    cols = write_simple_csv(csv)
    return csv, simple_layout, cols


#: A ``sensor_msgs/Imu`` bag layout (``.format(device=..., extra=...)``; ``extra`` goes under [layout]).
ROSBAG_IMU_LAYOUT = '[layout]\nformat = "rosbag"\n{extra}\n' + sensors_toml(
    "{device}", gyro_columns=[f"angular_velocity.{a}" for a in "xyz"],
    accel_columns=[f"linear_acceleration.{a}" for a in "xyz"], accel_unit="m/s^2")

#: A PX4 ``sensor_combined`` ULog layout (``.format(device=..., extra=...)``).
ULOG_COMBINED_LAYOUT = '[layout]\nformat = "ulog"\n{extra}\n' + sensors_toml(
    "{device}", gyro_columns=[f"gyro_rad[{i}]" for i in range(3)],
    accel_columns=[f"accelerometer_m_s2[{i}]" for i in range(3)], accel_unit="m/s^2")
