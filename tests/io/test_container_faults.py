"""Faults of the containers rather than the samples: a ULog that pyulog flags as corrupt or that is cut short, an LVM
file cut mid-line, a Parquet data page overwritten, several publishers on one ROS topic; FIFOs and devices that would
block for ever; error lines that could quote a file that is not a recording; and DASK_WORKERS=0.
"""

from __future__ import annotations

import os
import re
import struct
import threading
import warnings

import numpy as np
import pytest

from imuchar_helpers.errors import ImucharError, ImucharWarning
from imuchar_helpers.io.layout import load_layout
from imuchar_helpers.io.recording import read_recording
from imuchar_helpers.io.validation import quoted

from test_fault_table import FAULTS, write

GOOD = FAULTS[0]


def read(path, layout):
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", ImucharWarning)
        run = read_recording(path, load_layout(layout))
    return run, [str(w.message) for w in caught if issubclass(w.category, ImucharWarning)]


# --------------------------------------------------------------------------- ULog


def _ulog_data_offsets(raw: bytes) -> list[int]:
    """The offsets of the data ('D') messages of a ULog written by tests/io/test_ulog.write_ulog."""
    offsets, position = [], 16
    while position + 3 <= len(raw):
        size, kind = struct.unpack_from("<HB", raw, position)
        if kind == ord("D"):
            offsets.append(position)
        position += 3 + size
    return offsets


def test_a_ulog_flagged_corrupt_by_pyulog_is_a_warning(tmp_path):
    pytest.importorskip("pyulog")
    path, layout = write("ulog", GOOD, tmp_path)
    raw = path.read_bytes()
    at = _ulog_data_offsets(raw)[600]
    path.write_bytes(raw[:at] + b"\0\0\0" + raw[at:])  # three zero bytes: a message of size 0 and type 0
    from pyulog import ULog

    assert ULog(str(path)).file_corruption  # what the reader must not ignore
    run, messages = read(path, layout)
    assert any(re.search(r"run\.ulg: the log is corrupt \(pyulog found damaged messages and skipped them\).*copy the "
                         r"log again", m)
               for m in messages), messages
    assert len(run) >= 1199


def test_a_ulog_cut_at_half_is_a_warning_and_keeps_the_samples_before(tmp_path):
    pytest.importorskip("pyulog")
    path, layout = write("ulog", GOOD, tmp_path)
    raw = path.read_bytes()
    at = _ulog_data_offsets(raw)[600] + 7  # in the middle of a message
    path.write_bytes(raw[:at])
    run, messages = read(path, layout)
    assert any(re.search(r"the log is cut short \(its last message is incomplete", m) for m in messages), messages
    assert len(run) == 600


def test_a_complete_ulog_says_nothing(tmp_path):
    pytest.importorskip("pyulog")
    path, layout = write("ulog", GOOD, tmp_path)
    assert read(path, layout)[1] == []


# --------------------------------------------------------------------------- LVM, Parquet


def test_an_lvm_cut_mid_line_drops_that_line_with_a_warning(tmp_path):
    path, layout = write("lvm", GOOD, tmp_path)
    text = path.read_text()
    path.write_text(text[: text.rstrip("\n").rfind("\t") + 3])  # the last number cut to two characters, no line end
    run, messages = read(path, layout)
    assert any(re.search(r"rig\.lvm line \d+: the file ends mid-line \(no line end: cut off.*that last line is dropped",
                         m)
               for m in messages), messages
    assert len(run) == 1199


def test_a_parquet_data_page_overwritten_with_absurd_values_fails_the_value_limit(tmp_path):
    import pyarrow as pa
    import pyarrow.parquet as pq

    path, layout = write("parquet", GOOD, tmp_path)
    table = pq.read_table(path)
    pq.write_table(table, path, compression="none", use_dictionary=False)
    raw = bytearray(path.read_bytes())
    gx = table.column("gx").to_numpy()
    at = raw.find(gx[500:508].tobytes())
    assert at > 0
    raw[at:at + 64] = np.linspace(700.0, 2360.0, 8).tobytes()  # 64 bytes of one page overwritten
    path.write_bytes(bytes(raw))
    with pytest.raises(ImucharError, match=r"run\.parquet sample 501: column 'gx' \(imu gyro x\): 4\.01e\+04 deg/s is "
                                           r"beyond any gyro \(limit 30000 deg/s\); .*the recording is corrupt there: "
                                           r"copy it again"):
        read(path, layout)
    assert pa is not None


def test_a_parquet_page_with_a_checksum_that_no_longer_matches_is_an_error(tmp_path):
    import pyarrow.parquet as pq

    path, layout = write("parquet", GOOD, tmp_path)
    table = pq.read_table(path)
    pq.write_table(table, path, compression="none", use_dictionary=False, write_page_checksum=True)
    raw = bytearray(path.read_bytes())
    at = raw.find(table.column("gx").to_numpy()[500:508].tobytes())
    raw[at + 3] ^= 0x40  # one flipped bit
    path.write_bytes(bytes(raw))
    with pytest.raises(ImucharError, match=r"run\.parquet: cannot be read as Parquet \(.*\); the file is damaged: copy "
                                           r"it again"):
        read(path, layout)


# --------------------------------------------------------------------------- several publishers on one topic


def _two_publishers(tmp_path, *, how: str):
    """A bag whose /imu/data carries two sensors at 250 Hz each: by frame_id, by ROS 1 node, or by interleaved
    stamps.
    """
    pytest.importorskip("rosbags")
    from rosbags.typesys import Stores, get_typestore

    from test_rosbag import _imu, layout

    ros1 = how not in ("interleaved", "in-order")
    store = get_typestore(Stores.ROS1_NOETIC if ros1 else Stores.ROS2_HUMBLE)
    t0, step = 1_700_000_000_000_000_000, 4_000_000
    records = []
    for k in range(500):
        for sensor in (0, 1):
            stamp = t0 + k * step + sensor * 1_300_000
            message = _imu(store, stamp, (0.01, 0.02, 0.03), (0.0, 0.0, 9.81), ros1=ros1)
            if how == "frame_id":
                message.header.frame_id = f"imu_{sensor}"
            # "interleaved": the first sensor's messages arrive 6 ms after their stamp, the second's 2 ms, so stamps go
            # back
            # as received; "in-order": both arrive 2 ms after their stamp, so the merged stamps only alternate their
            # steps
            records.append((stamp + (6_000_000 if sensor == 0 and how == "interleaved" else 2_000_000), sensor,
                            message))
    records.sort(key=lambda r: r[0])
    if ros1:
        from rosbags.rosbag1 import Writer

        path = tmp_path / "two.bag"
        with Writer(path) as writer:
            if how == "node":
                connections = [writer.add_connection("/imu/data", "sensor_msgs/msg/Imu", typestore=store,
                                                     callerid=f"/driver_{i}")
                               for i in (0, 1)]
            else:
                connections = [writer.add_connection("/imu/data", "sensor_msgs/msg/Imu", typestore=store)] * 2
            for receive, sensor, message in records:
                writer.write(connections[sensor], receive, store.serialize_ros1(message, "sensor_msgs/msg/Imu"))
    else:
        from rosbags.rosbag2 import StoragePlugin, Writer

        path = tmp_path / "two_bag"
        with Writer(path, version=9, storage_plugin=StoragePlugin.MCAP) as writer:
            connection = writer.add_connection("/imu/data", "sensor_msgs/msg/Imu", typestore=store)
            for receive, _, message in records:
                writer.write(connection, receive, store.serialize_cdr(message, "sensor_msgs/msg/Imu"))
    return path, layout(tmp_path).path


@pytest.mark.parametrize("how, pattern", [
    ("frame_id", r"topic /imu/data carries 2 sensors \(header\.frame_id 'imu_\d' \(500\), 'imu_\d' \(500\)\); several "
                 r"publishers on one topic cannot be one run: record each sensor on its own topic, or split the bag by "
                 r"frame_id"),
    ("node", r"topic /imu/data has 2 publishers \('/driver_0' \(500 messages\), '/driver_1' \(500 messages\)\); "
             r"several publishers"),
    ("interleaved", r"the header stamps on /imu/data go back in \d+ of 1000 messages as received: two stamp sequences "
                    r"interleave"),
    ("in-order", r"the header stamps on /imu/data are two interleaved sequences \(steps alternate between 1\.3 ms and "
                 r"2\.7 ms while every second stamp is 4 ms on\): several publishers on one topic cannot be one run"),
])
def test_several_publishers_on_one_topic_are_refused_with_one_line(tmp_path, how, pattern):
    path, layout = _two_publishers(tmp_path, how=how)
    with pytest.raises(ImucharError, match=pattern) as caught:
        read(path, layout)
    assert "\n" not in str(caught.value)


# --------------------------------------------------------------------------- no hangs


def _within(seconds: float, call):
    """``call()``'s error within ``seconds`` (a daemon thread: a hang fails the test instead of blocking it)."""
    outcome = {}

    def run():
        try:
            call()
        except BaseException as exc:  # noqa: BLE001 - reported below
            outcome["error"] = exc

    thread = threading.Thread(target=run, daemon=True)
    thread.start()
    thread.join(seconds)
    assert not thread.is_alive(), f"still blocked after {seconds} s"
    return outcome.get("error")


@pytest.mark.parametrize("reader", ["csv", "parquet", "lvm", "ros1", "ulog", "ros2-folder", "ros2-file", "new-layout",
                                    "new-layout-ros2"])
def test_a_fifo_is_refused_at_once_with_one_line(tmp_path, reader):
    if reader.startswith("ros"):
        pytest.importorskip("rosbags")
    if reader.startswith("new-layout-ros"):
        pytest.importorskip("rosbags")
    kind = {"ros2-folder": "ros2", "ros2-file": "ros2", "new-layout": "csv",
            "new-layout-ros2": "ros2"}.get(reader, reader)
    path, layout = write(kind, GOOD, tmp_path)
    if kind == "ros2":
        (storage,) = list(path.glob("*.mcap"))
        storage.unlink()
        os.mkfifo(storage)
        fifo = storage
        target = storage if reader == "ros2-file" else path
    else:
        path.unlink()
        os.mkfifo(path)
        fifo = target = path
    if reader.startswith("new-layout"):
        from imuchar_helpers.io.layout_guess import guess

        error = _within(10, lambda: guess(target))
    else:
        error = _within(10, lambda: read_recording(target, load_layout(layout)))
    assert isinstance(error, ImucharError), error
    assert re.search(rf"{re.escape(str(fifo))}: is a FIFO \(named pipe\), not .*; copy the recording into a regular "
                     r"file", str(error)), error
    assert "\n" not in str(error)


def test_a_device_is_refused_by_the_new_readers(tmp_path):
    path, layout = write("parquet", GOOD, tmp_path)
    text = layout.read_text()
    for fmt in ("parquet", "lvm", "ulog"):
        layout.write_text(text.replace('format = "parquet"', f'format = "{fmt}"').replace('[time]\ncolumn = "t"\nunit '
                                                                                          '= "ms"\n', "")
                          if fmt == "lvm" else text.replace('format = "parquet"', f'format = "{fmt}"'))
        error = _within(10, lambda: read_recording("/dev/zero", load_layout(layout)))
        assert isinstance(error, ImucharError) and "/dev/zero: is a character device, not" in str(error), (fmt, error)


def test_zero_dask_workers_fail_at_once_with_one_line(monkeypatch, capsys, tmp_path):
    from imuchar_helpers.pipeline import cli, distributed

    monkeypatch.delenv("IMUCHAR_DASK_WORKERS", raising=False)
    for value in ("0", "-1", "two"):
        monkeypatch.setenv("DASK_WORKERS", value)
        with pytest.raises(ImucharError, match=rf"DASK_WORKERS='{value}' is not a whole number of local worker "
                                               r"processes from 1"):
            distributed.settings()
    monkeypatch.setenv("DASK", "local")
    monkeypatch.setenv("DASK_WORKERS", "0")
    (tmp_path / "runs.toml").write_text("")
    args = ["report", "--runs", str(tmp_path / "runs.toml"), "--out", str(tmp_path / "out")]
    code = _within(10, lambda: (_ for _ in ()).throw(SystemExit(cli.main(args))))
    assert isinstance(code, SystemExit) and code.code == 2
    captured = capsys.readouterr()
    lines = [line for line in (captured.out + captured.err).splitlines() if line.strip()]
    assert lines == ["error: DASK_WORKERS='0' is not a whole number of local worker processes from 1 to 256; "
                     "give e.g. DASK_WORKERS=2 (the default)"], lines
    monkeypatch.setenv("DASK_WORKERS", "3")
    assert distributed.settings().workers == 3


# --------------------------------------------------------------------------- what an error line may quote


SECRET = "root:$6$s3cr3tHASHs3cr3t:19000:0:99999:7:::\nbin:*:19000:0:99999:7:::\n"


@pytest.mark.parametrize("reader", ["csv", "csv-no-header", "parquet", "lvm", "ulog", "ros1"])
def test_an_error_line_never_quotes_a_file_that_is_not_a_recording(tmp_path, reader):
    """A manifest naming /etc/shadow (here a file like it) must not put its first line into the message."""
    kind = {"csv-no-header": "csv"}.get(reader, reader)
    if kind == "ros1":
        pytest.importorskip("rosbags")
    path, layout = write(kind, GOOD, tmp_path)
    secret = tmp_path / ("shadow" + path.suffix)
    secret.write_text(SECRET)
    if reader == "csv-no-header":
        layout.write_text(layout.read_text().replace("header = true", "header = false").replace('"t"', "1")
                          .replace('"gx", "gy", "gz"', "2, 3, 4").replace('"ax", "ay", "az"', "1, 1, 1"))
        layout.write_text(layout.read_text().replace("2, 3, 4", "1, 2, 3").replace("1, 1, 1", "4, 5, 6")
                          .replace("column = 1", "column = 7"))
    error = _within(10, lambda: read_recording(secret, load_layout(layout)))
    assert isinstance(error, ImucharError), error
    message = str(error)
    assert "s3cr3t" not in message and "root:" not in message and "99999" not in message, message
    assert "\n" not in message and str(secret) in message


def test_a_cell_is_quoted_bounded_and_escaped(tmp_path):
    path, layout = write("csv", GOOD, tmp_path)
    lines = path.read_text().splitlines(keepends=True)
    cells = lines[5].split(",")
    cells[1] = "\x1b[31m" + "x" * 300
    lines[5] = ",".join(cells)
    path.write_text("".join(lines))
    with pytest.raises(ImucharError) as caught:
        read(path, layout)
    message = str(caught.value)
    assert "\x1b" not in message and "\\x1b[31m" in message and "x" * 81 not in message and " ..." in message, message
    assert re.search(r"run\.csv line 6, column 2 \(imu gyro x\): '\\x1b\[31mx+' \.\.\. is not a number",
                     message), message


def test_quoted():
    assert quoted("abc") == "'abc'"
    assert quoted("a'b\\c\n\t\x00") == "'a\\'b\\\\c\\n\\t\\x00'"
    assert quoted("y" * 100) == "'" + "y" * 80 + "' ..."


# --------------------------------------------------------------------------- make new-layout's time unit


@pytest.mark.parametrize("fs, unit, write_unit, n, want", [
    (5.0, "s", 1.0, 6000, "s"),  # a 5 Hz CSV in s: not 5000 Hz in ms (a 1.2 s record)
    (100.0, "ms", 1e3, 6000, "ms"),
    (1000.0, "us", 1e6, 20000, "us"),
    (1000.0, "ms", 1e3, 60000, "ms"),  # integer ms at 1 kHz: not 1 Hz in s
    (250.0, "ns", 1e9, 3000, "ns"),
])
def test_the_guessed_time_unit_follows_the_validation_rules(tmp_path, fs, unit, write_unit, n, want):
    from imuchar_helpers.io.layout_guess import guess

    rng = np.random.default_rng(1)
    path = tmp_path / "run.csv"
    t = np.arange(n) / fs * write_unit
    data = np.column_stack([t, 1e-3 * rng.standard_normal((n, 3)), np.tile([0.1, -0.2, 9.81], (n, 1))])
    np.savetxt(path, data, fmt="%.10g", delimiter=",", header="time,gx,gy,gz,ax,ay,az", comments="")
    result = guess(path)
    assert f'unit = "{want}"  # GUESS' in result.toml, result.toml
    note = next(note for note in result.notes if note.startswith("time:"))
    assert f"{fs:.4g} Hz if in {want}" in note, note


def test_a_bag_whose_index_counts_other_messages_than_it_holds_is_a_warning(tmp_path):
    pytest.importorskip("rosbags")
    path, layout = write("ros2", GOOD, tmp_path)
    meta = path / "metadata.yaml"
    meta.write_text(meta.read_text().replace("message_count: 1200", "message_count: 1300"))
    run, messages = read(path, layout)
    assert len(run) == 1200
    assert any(re.search(r"run_bag: the bag's index counts 1300 messages on /imu/data but 1200 were read \(a damaged "
                         r"or re-indexed bag\); the messages read are used", m) for m in messages), messages
