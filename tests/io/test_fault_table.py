"""One table of faults in the samples, run through every reader: the CSV reader in memory and its chunked
conversion (the cache's path for files over 128 MB, forced here by lowering the limit), Parquet, LVM, a ROS 1 bag,
a ROS 2 (MCAP) bag and a PX4 ULog. Each fault is written into each format with the project's own fixture writers,
read through a layout of that format, and must give the same message and the same fix
(:mod:`imuchar_helpers.io.validation`); a fault a format cannot hold (a declared time unit in a bag) is left out.
"""

from __future__ import annotations

import re
import warnings
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pytest

from imuchar_helpers.errors import ImucharError, ImucharWarning
from imuchar_helpers.io import cache
from imuchar_helpers.io.cache import chunked as streamed
from imuchar_helpers.io.cache import conversion
from imuchar_helpers.io.layout import load_layout
from imuchar_helpers.io.recording import read_recording

from conftest import ROSBAG_IMU_LAYOUT, ULOG_COMBINED_LAYOUT
from helpers import sensors_toml

pa = pytest.importorskip("pyarrow")
pq = pytest.importorskip("pyarrow.parquet")

READERS = ("csv", "chunked", "parquet", "lvm", "ros1", "ros2", "ulog")
#: Readers whose time unit the layout declares (a bag's stamps are ns, an LVM file's time is s).
DECLARED_UNIT = ("csv", "chunked", "parquet", "ulog")
TABLES = ("csv", "chunked", "parquet", "lvm")


@dataclass(frozen=True)
class Record:
    """Samples to write: times (s), gyro (rad/s) and accel (m/s²), each (n, 3)."""

    t: np.ndarray
    gyro: np.ndarray
    accel: np.ndarray


def base(n: int = 1200, fs: float = 100.0, seed: int = 0) -> Record:
    rng = np.random.default_rng(seed)
    t = 1000.0 + np.arange(n) / fs
    gyro = np.array([0.001, -0.002, 0.003]) + 1e-3 * rng.standard_normal((n, 3))
    accel = np.array([0.05, -0.1, 9.81]) + 1e-2 * rng.standard_normal((n, 3))
    return Record(t, gyro, accel)


def _with_t(t) -> Record:
    r = base(len(t))
    return Record(np.asarray(t, dtype=float), r.gyro, r.accel)


def _spike() -> Record:
    r = base()
    gyro = r.gyro.copy()
    gyro[500:510, 0] = np.linspace(700.0, 2360.0, 10)  # what 64 flipped bytes of a data page gave, rad/s
    return Record(r.t, gyro, r.accel)


def _jump() -> Record:
    t = base().t.copy()
    t[600:] += 3600.0
    return _with_t(t)


def _twice_the_rate() -> Record:
    steps = np.r_[np.full(600, 0.01), np.full(599, 0.005)]
    return _with_t(1000.0 + np.r_[0.0, np.cumsum(steps)])


def _pause() -> Record:
    # 4 min at 10 Hz with a 2 min pause in the middle: the rate over the span would be half the true one
    # (a 10-minute pause inside a 20-minute record, at a rate a bag fixture can hold).
    t = 1000.0 + np.arange(1200) / 10.0
    t[600:] += 120.0
    return _with_t(t)


def _repeated() -> Record:
    t = base().t.copy()
    t[[100, 200, 300]] = t[[99, 199, 299]]
    return _with_t(t)


def _swapped() -> Record:
    t = base().t.copy()
    t[[100, 101]] = t[[101, 100]]
    return _with_t(t)


def _coarse() -> Record:
    t = base().t.copy()
    t[1::2] = t[0::2]  # every second stamp repeats the one before: a clock at half the rate
    return _with_t(t)


@dataclass(frozen=True)
class Fault:
    name: str
    outcome: str  # "error", "warning" or "works"
    pattern: str  # the message and its fix
    record: object = base
    rate: float | None = None  # [layout] sample_rate_hz
    unit: str = "ms"  # the unit the time is written in (table / ULog) ...
    declared: str | None = None  # ... and the unit the layout declares (default: the same)
    gyro_twice: bool = False
    gyro_by_index: bool = False  # gyro y mapped by the 1-based index of gyro x's column, x by its name
    readers: tuple[str, ...] = READERS
    other: dict = field(default_factory=dict)  # reader -> (outcome, pattern) where a format decides otherwise


FAULTS = [
    Fault("good", "works", ""),
    Fault("gyro-beyond-any-sensor", "error",
          r"\(imu gyro x\)[^;]*4\.01e\+04 deg/s,? (is )?beyond any gyro \(limit 30000 deg/s\); check the layout's unit "
          r"and column map, and if they are right the recording is corrupt there: copy it again", record=_spike),
    Fault("rate-override-50-percent-off", "error",
          r"sample_rate_hz = 150 in \[layout\] but the .* gives 100 Hz \(1\.5× apart\); remove the override, or fix "
          r"the \[time\] unit",
          rate=150.0),
    Fault("rate-override-25-percent-off", "error", r"sample_rate_hz = 125 in \[layout\] but the .* gives 100 Hz "
                                                   r"\(1\.25× apart\)",
          rate=125.0),
    Fault("rate-override-5-percent-off", "warning", r"sample_rate_hz = 105 in \[layout\] is 5\.0 % from the .*100 Hz; "
                                                    r".*fix whichever is wrong",
          rate=105.0),
    Fault("ms-declared-s-median-step-exactly-10-s", "error",
          r"median time step is 10 s, a 0\.1 Hz record, which no IMU log is .*set unit = \"ms\" in \[time\].*\(the "
          r"gyro's unit is not the cause\)",
          declared="s", readers=DECLARED_UNIT),
    Fault("ns-declared-us", "error",
          r"median time step is 4 s, a 0\.25 Hz record, which no IMU log is .*set unit = \"ns\" in \[time\].*\(the "
          r"gyro's unit is not the cause\)",
          record=lambda: base(fs=250.0), unit="ns", declared="us", readers=DECLARED_UNIT),
    Fault("us-declared-ms", "error",
          r"median time step is 4 s, a 0\.25 Hz record, which no IMU log is .*set unit = \"us\" in \[time\]",
          record=lambda: base(fs=250.0), unit="us", declared="ms", readers=DECLARED_UNIT),
    Fault("one-hour-jump", "error",
          r"jumps by 3600\.01 s \(3\.6e\+05 steps of 0\.01 s\): the rate over the span would be 0\.3\d* Hz against 100 "
          r"Hz between samples; split the recording at the jump", record=_jump),
    Fault("second-half-at-twice-the-rate", "error",
          r"the rate changes inside the record, from 100 Hz to 200 Hz .*split the recording where the rate changes",
          record=_twice_the_rate),
    Fault("pause-of-half-the-span", "error",
          r"jumps by 120\.1 s .*: the rate over the span would be 4\.99\d* Hz against 10 Hz between samples; split the "
          r"recording", record=_pause),
    Fault("repeated-stamps", "warning", r"3 repeated timestamp\(s\); kept, and counted in the timing diagnostics",
          record=_repeated),
    Fault("every-second-stamp-repeated", "error", r"600 of 1199 time steps are zero .*too coarse for the rate, or rows "
                                                  r"were written twice",
          record=_coarse),
    Fault("two-stamps-swapped", "error", r"time goes backwards .*sort the rows by time or split the file into runs",
          record=_swapped, other={r: ("warning", r"1 (message|sample)\(s\) out of time order .*sorted by time")
                                  for r in ("ros1", "ros2", "ulog")}),
    Fault("one-column-mapped-twice", "error", r"is mapped twice, as imu gyro x and as imu gyro y; each column holds "
                                              r"one quantity",
          gyro_twice=True),
    Fault("one-column-mapped-twice-by-name-and-index", "error",
          r"(column 2 \('gx'\)|column 'gx'|channel 'gx') is mapped twice, as imu gyro x and as imu gyro y; each column "
          r"holds one quantity: fix the layout's column map", gyro_by_index=True, readers=TABLES),
]

CASES = [pytest.param(fault, reader, id=f"{fault.name}-{reader}") for fault in FAULTS for reader in fault.readers]


# --------------------------------------------------------------------------- writers, one per format

_STORE = {"s": 1.0, "ms": 1e3, "us": 1e6, "ns": 1e9}


def _table_columns(record: Record, unit: str) -> dict[str, np.ndarray]:
    columns = {"t": record.t * _STORE[unit]}
    for i, axis in enumerate("xyz"):
        columns[f"g{axis}"] = record.gyro[:, i]
    for i, axis in enumerate("xyz"):
        columns[f"a{axis}"] = record.accel[:, i]
    return columns


def _meta(fault: Fault) -> str:
    return f"sample_rate_hz = {fault.rate!r}\n" if fault.rate is not None else ""


def _gyro(names) -> list[str]:
    return [names[0], names[0], names[2]]


def write(reader: str, fault: Fault, folder: Path) -> tuple[Path, Path]:
    """The recording of ``fault`` in ``reader``'s format and its layout."""
    record = fault.record()
    declared = fault.declared or fault.unit
    layout = folder / f"{reader}.toml"
    if reader in ("csv", "chunked", "parquet"):
        columns = _table_columns(record, fault.unit)
        gyro = ["gx", "gy", "gz"]
        fmt = "" if reader != "parquet" else 'format = "parquet"\n'
        layout.write_text("[layout]\n" + fmt + ("header = true\n" if reader != "parquet" else "") + _meta(fault)
                          + f'\n[time]\ncolumn = "t"\nunit = "{declared}"\n\n'
                          + sensors_toml("imu", gyro_columns=_gyro(gyro) if fault.gyro_twice else gyro,
                                         accel_unit="m/s^2"))
        if fault.gyro_by_index:  # t is column 1, gx column 2
            layout.write_text(layout.read_text().replace('"gy"', "2"))
        if reader == "parquet":
            path = folder / "run.parquet"
            pq.write_table(pa.table(columns), path)
        else:
            path = folder / "run.csv"
            data = np.column_stack(list(columns.values()))
            np.savetxt(path, data, fmt="%.17g", delimiter=",", header=",".join(columns), comments="")
        return path, layout
    if reader == "lvm":
        columns = _table_columns(record, "s")
        names = ["time", "gx", "gy", "gz", "ax", "ay", "az"]
        n = record.t.size
        head = ("LabVIEW Measurement\t\nWriter_Version\t2\nSeparator\tTab\nDecimal_Separator\t.\nX_Columns\tNo\n"
                "***End_of_Header***\t\n\n"
                "Channels\t7\n" + "Samples" + f"\t{n}" * 7 + "\n" + "X0" + "\t0" * 7 + "\n" + "Delta_X" + "\t0.01" * 7
                + "\n***End_of_Header***\t\nX_Value\t" + "\t".join(names) + "\tComment\n")
        rows = "".join("\t" + "\t".join(repr(float(v)) for v in row) + "\n"
                       for row in np.column_stack(list(columns.values())))
        path = folder / "rig.lvm"
        path.write_text(head + rows)
        gyro = ["gx", "gy", "gz"]
        layout.write_text('[layout]\nformat = "lvm"\n' + _meta(fault) + "\n"
                          + sensors_toml("imu", gyro_columns=_gyro(gyro) if fault.gyro_twice else gyro,
                                         accel_unit="m/s^2"))
        if fault.gyro_by_index:  # an LVM file's channels are counted after its time column: gx is channel 1
            layout.write_text(layout.read_text().replace('"gy"', "1"))
        return path, layout
    if reader in ("ros1", "ros2"):
        from test_rosbag import write_bag

        stamps = np.round(record.t * 1e9).astype(np.int64)
        receive = np.round((1000.0 + np.arange(stamps.size) * (record.t[-1] - record.t[0]) / max(stamps.size - 1,
                                                                                                 1)) * 1e9
                           + 2e6).astype(np.int64)
        receive = np.maximum.accumulate(np.maximum(receive, stamps + 1_000_000))  # received after stamped, in order
        messages = [(int(r), int(s), tuple(g), tuple(a)) for r, s, g, a in zip(receive, stamps, record.gyro,
                                                                               record.accel)]
        path = write_bag(folder / ("run.bag" if reader == "ros1" else "run_bag"), {"/imu/data": messages},
                         kind="ros1" if reader == "ros1" else "mcap")
        text = ROSBAG_IMU_LAYOUT.replace("{device}", "imu").format(extra=_meta(fault))
        if fault.gyro_twice:
            text = text.replace('"angular_velocity.y"', '"angular_velocity.x"')
        layout.write_text(text)
        return path, layout
    if reader == "ulog":
        from test_ulog import write_ulog

        stamps = np.round(record.t * _STORE[fault.unit]).astype(np.int64)
        path = write_ulog(folder / "run.ulg", {("sensor_combined", 0): (stamps, record.gyro.astype(np.float32),
                                                                        record.accel.astype(np.float32))})
        extra = _meta(fault) + f'\n[time]\nunit = "{declared}"\n'
        text = ULOG_COMBINED_LAYOUT.replace("{device}", "imu").format(extra=extra)
        if fault.gyro_twice:
            text = text.replace('"gyro_rad[1]"', '"gyro_rad[0]"')
        layout.write_text(text)
        return path, layout
    raise AssertionError(reader)


def read(reader: str, path: Path, layout: Path, folder: Path, monkeypatch):
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", ImucharWarning)
        if reader == "chunked":
            monkeypatch.setattr(conversion, "IN_MEMORY_LIMIT_BYTES", 0)  # every CSV through the chunked conversion
            monkeypatch.setattr(streamed, "CHUNK_BYTES", 4096)  # and in many chunks
            run = cache.cached_run(path, load_layout(layout), root=folder / "cache")
        else:
            run = read_recording(path, load_layout(layout))
    return run, [str(w.message) for w in caught if issubclass(w.category, ImucharWarning)]


@pytest.mark.parametrize("fault, reader", CASES)
@pytest.mark.slow
def test_fault_table(tmp_path, monkeypatch, fault, reader):
    if reader in ("ros1", "ros2"):
        pytest.importorskip("rosbags")
    if reader == "ulog":
        pytest.importorskip("pyulog")
    outcome, pattern = fault.other.get(reader, (fault.outcome, fault.pattern))
    path, layout = write(reader, fault, tmp_path)
    try:
        run, messages = read(reader, path, layout, tmp_path, monkeypatch)
    except ImucharError as exc:
        message = str(exc)
        assert outcome == "error", f"{fault.name} through {reader} raised: {message}"
        assert "\n" not in message and str(tmp_path) in message, message
        assert re.search(pattern, message), message
        return
    assert outcome != "error", f"{fault.name} through {reader} should fail with /{pattern}/; warnings {messages}"
    if outcome == "warning":
        assert any(re.search(pattern, m) for m in messages), messages
    else:
        assert messages == [], messages
        assert run.sample_rate_hz == pytest.approx(100.0, rel=1e-6)
    assert len(run) >= 1199


def test_the_table_covers_every_reader_and_fault():
    covered = {(f.name, r) for f in FAULTS for r in f.readers}
    assert {r for _, r in covered} == set(READERS)
    assert len(FAULTS) >= 15 and len(covered) >= 90


@pytest.mark.parametrize("reader", ["csv", "chunked", "parquet"])
@pytest.mark.slow
def test_a_ten_minute_pause_inside_a_twenty_minute_record_is_not_a_66_hz_run(tmp_path, monkeypatch, reader):
    """20 minutes of samples at 100 Hz with a 10-minute pause after the first 10: the span's rate would be 66.7 Hz."""
    t = 1000.0 + np.arange(120_000) / 100.0
    t[60_000:] += 600.0
    fault = Fault("pause", "error", "", record=lambda: _with_t(t))
    path, layout = write(reader, fault, tmp_path)
    with pytest.raises(ImucharError, match=r"jumps by 600\.01 s \(6e\+04 steps of 0\.01 s\): the rate over the span "
                                           r"would be 66\.67 Hz against 100 Hz between samples; split the recording at "
                                           r"the jump"):
        read(reader, path, layout, tmp_path, monkeypatch)


def test_an_override_beside_a_jump_is_checked_against_the_steps_not_the_span(tmp_path, monkeypatch):
    t = base().t.copy()
    t[600:] += 3600.0
    right = Fault("jump-with-override", "warning", "", record=lambda: _with_t(t), rate=100.0)
    run, messages = read("csv", *write("csv", right, tmp_path), tmp_path, monkeypatch)
    assert run.sample_rate_hz == 100.0
    assert any(re.search(r"jumps by 3600\.01 s .*; the samples either side are kept", m) for m in messages), messages
    assert not any("sample_rate_hz" in m for m in messages), messages
    wrong = Fault("jump-with-wrong-override", "error", "", record=lambda: _with_t(t), rate=150.0)
    with pytest.raises(ImucharError, match=r"sample_rate_hz = 150 in \[layout\] but the time column of run\.csv gives "
                                           r"100 Hz"):
        read("csv", *write("csv", wrong, tmp_path), tmp_path, monkeypatch)


def test_many_short_gaps_that_move_the_rate_are_an_error_and_a_few_say_nothing(tmp_path, monkeypatch):
    """Gaps shorter than 1 s (50 lost samples each, 30 of them in a 1200-sample record) move the span's rate too."""
    t = base(n=3000).t.copy()
    for k in range(100, 3000, 100):
        t[k:] += 0.5
    lossy = Fault("short-gaps", "error", "", record=lambda: _with_t(t))
    with pytest.raises(ImucharError, match=r"jumps by 0\.51 s \(51 steps of 0\.01 s\), 29 gaps in all .*: the rate "
                                           r"over the span would be 67\.\d+ Hz against 100 Hz between samples"):
        read("csv", *write("csv", lossy, tmp_path), tmp_path, monkeypatch)
    t = base(n=3000).t.copy()
    t[1500:] += 0.5
    run, messages = read("csv", *write("csv", Fault("one-gap", "works", "", record=lambda: _with_t(t)), tmp_path),
                         tmp_path, monkeypatch)
    assert messages == [] and run.sample_rate_hz == pytest.approx(2999 / 30.49)
