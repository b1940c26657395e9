"""ROS 1 and ROS 2 bags through a layout: the real Phidgets bags against rosbags' own reader, and tiny bags
written here with rosbags' writer to pin the edge cases (no header stamps, out-of-order and duplicated stamps,
two Imu topics, a sqlite3 ROS 2 bag).
"""

from __future__ import annotations

import math
import re
import warnings

import numpy as np
import pytest

from imuchar_helpers.analysis.statistics import bias_std_table
from imuchar_helpers.analysis.timing import clock_comparison
from imuchar_helpers.errors import ImucharError, ImucharWarning
from imuchar_helpers.io.layout import load_layout
from imuchar_helpers.io.recording import read_recording
from imuchar_helpers.io.rosbag import bag_topics

from conftest import ROSBAG_IMU_LAYOUT

rosbags = pytest.importorskip("rosbags")
from rosbags.typesys import Stores, get_typestore  # noqa: E402

IMU_LAYOUT = ROSBAG_IMU_LAYOUT.replace("{device}", "imu")


def layout(tmp_path, extra: str = "", name: str = "bag.toml"):
    path = tmp_path / name
    path.write_text(IMU_LAYOUT.format(extra=extra))
    return load_layout(path)


def _imu(typestore, stamp_ns: int, gyro, accel, *, ros1: bool):
    types = typestore.types
    time = types["builtin_interfaces/msg/Time"](sec=stamp_ns // 1_000_000_000, nanosec=stamp_ns % 1_000_000_000)
    header = (types["std_msgs/msg/Header"](seq=0, stamp=time, frame_id="imu") if ros1
              else types["std_msgs/msg/Header"](stamp=time, frame_id="imu"))
    vector = types["geometry_msgs/msg/Vector3"]
    return types["sensor_msgs/msg/Imu"](
        header=header, orientation=types["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=0.0, w=1.0),
        orientation_covariance=np.zeros(9), angular_velocity=vector(x=gyro[0], y=gyro[1], z=gyro[2]),
        angular_velocity_covariance=np.zeros(9), linear_acceleration=vector(x=accel[0], y=accel[1], z=accel[2]),
        linear_acceleration_covariance=np.zeros(9))


def write_bag(path, topics: dict, *, kind: str = "ros1"):
    """A bag at ``path`` with ``topics = {topic: [(receive_ns, stamp_ns, gyro, accel), ...]}``.

    ``kind`` is "ros1" (a .bag file), "sqlite3" or "mcap" (a ROS 2 bag folder). A message
    whose stamp is None is written as a geometry_msgs/Vector3 (no header) holding the gyro.
    """
    ros1 = kind == "ros1"
    typestore = get_typestore(Stores.ROS1_NOETIC if ros1 else Stores.ROS2_HUMBLE)
    if ros1:
        from rosbags.rosbag1 import Writer

        writer = Writer(path)
        serialize = typestore.serialize_ros1
    else:
        from rosbags.rosbag2 import StoragePlugin, Writer

        writer = Writer(path, version=9,
                        storage_plugin=StoragePlugin.SQLITE3 if kind == "sqlite3" else StoragePlugin.MCAP)
        serialize = typestore.serialize_cdr
    records = []
    with writer:
        for topic, messages in topics.items():
            headless = messages[0][1] is None
            msgtype = "geometry_msgs/msg/Vector3" if headless else "sensor_msgs/msg/Imu"
            connection = writer.add_connection(topic, msgtype, typestore=typestore)
            for receive, stamp, gyro, accel in messages:
                message = (typestore.types[msgtype](x=gyro[0], y=gyro[1], z=gyro[2]) if headless
                           else _imu(typestore, stamp, gyro, accel, ros1=ros1))
                records.append((receive, connection, serialize(message, msgtype)))
        for receive, connection, data in sorted(records, key=lambda r: r[0]):
            writer.write(connection, receive, data)
    return path


def messages(n=50, *, fs=100.0, t0=1_700_000_000_000_000_000, latency_ns=2_000_000, seed=0):
    rng = np.random.default_rng(seed)
    step = int(1e9 / fs)
    out = []
    for i in range(n):
        stamp = t0 + i * step
        gyro = tuple(0.01 * k + 1e-3 * rng.standard_normal() for k in (1, 2, 3))
        accel = (0.1 + 0.01 * rng.standard_normal(), -0.2 + 0.01 * rng.standard_normal(),
                 9.81 + 0.01 * rng.standard_normal())
        out.append((stamp + latency_ns + int(rng.integers(0, 500_000)), stamp, gyro, accel))
    return out


def read(path, lay, **kwargs):
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", ImucharWarning)
        run = read_recording(path, lay, **kwargs)
    return run, [str(w.message) for w in caught if issubclass(w.category, ImucharWarning)]


@pytest.mark.parametrize("kind", ["ros1", "sqlite3", "mcap"])
def test_tiny_bag_values_times_and_units(tmp_path, kind):
    written = messages(40)
    path = write_bag(tmp_path / ("run.bag" if kind == "ros1" else "run"), {"/imu/data": written}, kind=kind)
    run, caught = read(path, layout(tmp_path))
    assert not caught
    assert len(run) == 40 and run.time_source == "header stamp"
    np.testing.assert_allclose(run.time_s, [m[1] / 1e9 for m in written], rtol=0, atol=1e-6)
    np.testing.assert_allclose(run.clocks["receive time"], [m[0] / 1e9 for m in written], rtol=0, atol=1e-6)
    np.testing.assert_allclose(run.values("imu", "gyro"), np.degrees([m[2] for m in written]), rtol=1e-15)
    np.testing.assert_allclose(run.values("imu", "accel"), [m[3] for m in written], rtol=1e-15)
    assert run.sample_rate_hz == pytest.approx(100.0, rel=1e-6)
    comparison = clock_comparison(run.time_s, run.clocks["receive time"])
    assert 2e-3 <= comparison.offset_mean_s <= 2.5e-3 and comparison.n_out_of_order == 0


def test_sqlite3_bag_named_by_its_db3_file(tmp_path):
    path = write_bag(tmp_path / "run", {"/imu": messages(20)}, kind="sqlite3")
    (db3,) = path.glob("*.db3")
    run, _ = read(db3, layout(tmp_path))
    assert len(run) == 20


def test_receive_time_on_request(tmp_path):
    written = messages(30)
    path = write_bag(tmp_path / "run.bag", {"/imu": written})
    run, _ = read(path, layout(tmp_path, '[time]\nsource = "receive"'))
    assert run.time_source == "receive time" and "header stamp" in run.clocks
    np.testing.assert_allclose(run.time_s, [m[0] / 1e9 for m in written], rtol=0, atol=1e-6)


def test_no_header_stamps_falls_back_to_receive_time_with_a_warning(tmp_path):
    written = [(receive, 0, gyro, accel) for receive, _, gyro, accel in messages(30)]
    path = write_bag(tmp_path / "run.bag", {"/imu": written})
    run, caught = read(path, layout(tmp_path))
    assert run.time_source == "receive time" and not run.clocks
    assert any("no header stamps (every header stamp is zero)" in m and 'source = "receive"' in m for m in caught)
    np.testing.assert_allclose(run.time_s, [m[0] / 1e9 for m in written], rtol=0, atol=1e-6)


def test_message_without_a_header_uses_receive_time(tmp_path):
    written = [(receive, None, gyro, accel) for receive, _, gyro, accel in messages(25)]
    path = write_bag(tmp_path / "run.bag", {"/gyro": written})
    lay_path = tmp_path / "vec.toml"
    lay_path.write_text('[layout]\nformat = "rosbag"\ntopic = "/gyro"\n[devices.g.gyro]\ncolumns = ["x", "y", '
                        '"z"]\nunit = "rad/s"\n')
    run, caught = read(path, load_layout(lay_path))
    assert run.time_source == "receive time" and any("its messages have no header" in m for m in caught)
    np.testing.assert_allclose(run.values("g", "gyro")[:, 2], np.degrees([m[2][2] for m in written]), rtol=1e-15)


def test_some_zero_stamps_is_an_error_that_names_the_fix(tmp_path):
    written = messages(30)
    written[7] = (written[7][0], 0, written[7][2], written[7][3])
    path = write_bag(tmp_path / "run.bag", {"/imu": written})
    with pytest.raises(ImucharError, match=r"1 of 30 messages on /imu have no header stamp .* message 8\); set "
                                           r"\[time\] source = \"receive\""):
        read(path, layout(tmp_path))


def test_out_of_order_stamps_are_sorted_and_counted(tmp_path):
    written = messages(40)
    # Messages 10 and 11 arrive in the opposite order of their stamps (the receive order stays increasing).
    (r10, s10, g10, a10), (r11, s11, g11, a11) = written[10], written[11]
    written[10], written[11] = (r10, s11, g11, a11), (r11, s10, g10, a10)
    path = write_bag(tmp_path / "run.bag", {"/imu": written})
    run, caught = read(path, layout(tmp_path))
    assert any("1 message(s) out of time order" in m and "sorted by time" in m for m in caught)
    assert np.all(np.diff(run.time_s) > 0)
    order = sorted(range(40), key=lambda i: written[i][1])
    np.testing.assert_allclose(run.values("imu", "gyro")[:, 0], np.degrees([written[i][2][0] for i in order]),
                               rtol=1e-15)
    comparison = clock_comparison(run.time_s, run.clocks["receive time"])
    assert comparison.n_out_of_order == 1


def test_duplicated_stamps_are_kept_and_counted(tmp_path):
    written = messages(40)
    for i in (5, 20):
        written[i + 1] = (written[i + 1][0], written[i][1], written[i + 1][2], written[i + 1][3])
    path = write_bag(tmp_path / "run.bag", {"/imu": written})
    run, caught = read(path, layout(tmp_path))
    assert len(run) == 40
    assert any("2 repeated timestamp(s); kept" in m for m in caught)
    assert int((np.diff(run.time_s) == 0).sum()) == 2


def test_two_imu_topics_without_topic_is_an_error_listing_both(tmp_path):
    path = write_bag(tmp_path / "run.bag", {"/imu/a": messages(30, fs=100.0), "/imu/b": messages(12, fs=50.0, seed=1)})
    with pytest.raises(ImucharError) as info:
        read(path, layout(tmp_path))
    message = str(info.value)
    assert "2 sensor_msgs/Imu topics" in message and 'set topic = "/imu/a"' in message
    assert re.search(r"/imu/a \(sensor_msgs/msg/Imu, 30 messages, (99|100)\.?\d* Hz\)", message), message
    assert re.search(r"/imu/b \(sensor_msgs/msg/Imu, 12 messages, (49|50)\.?\d* Hz\)", message), message
    run, _ = read(path, layout(tmp_path, 'topic = "/imu/b"'))
    assert len(run) == 12
    topics = {t.topic: t for t in bag_topics(path)}
    assert topics["/imu/a"].count == 30 and topics["/imu/a"].is_imu


def _two_device_layout(tmp_path, layout_topic: str = ""):
    """Devices imu (the layout's topic, or the bag's only other one) and odom (its own topic /imu/b)."""
    odom = ROSBAG_IMU_LAYOUT.replace("{device}", "odom").split("\n", 3)[3]  # odom's sensor tables
    text = IMU_LAYOUT.format(extra=layout_topic) + '\n[devices.odom]\ntopic = "/imu/b"\n' + odom
    path = tmp_path / "two.toml"
    path.write_text(text)
    return load_layout(path)


def test_a_device_topic_leaves_the_layouts_topic_as_written(tmp_path):
    both = _two_device_layout(tmp_path, 'topic = "/imu/a"')
    assert both.topic == "/imu/a" and both.device_topics == {"odom": "/imu/b"}
    assert both.clock_groups() == (("imu",), ("odom",)) and both.clock_groups(["odom"]) == (("odom",),)
    alone = _two_device_layout(tmp_path)
    assert alone.topic is None and alone.device_topics == {"odom": "/imu/b"}  # not odom's topic
    assert layout(tmp_path).clock_groups() == (("imu",),)


def test_devices_on_two_topics_are_read_each_on_its_own_clock(tmp_path):
    from imuchar_helpers.io.recording import read_parts
    from imuchar_helpers.io.records import RunParts

    a, b = messages(30, fs=100.0), messages(12, fs=50.0, seed=1, t0=1_700_000_000_001_000_000)
    path = write_bag(tmp_path / "run.bag", {"/imu/a": a, "/imu/b": b})
    lay = _two_device_layout(tmp_path, 'topic = "/imu/a"')
    data = read_parts(path, lay)
    assert isinstance(data, RunParts) and data.devices == ("imu", "odom") and len(data.parts) == 2
    imu, odom = data.data_for("imu"), data.data_for("odom")
    np.testing.assert_allclose(imu.time_s, [m[1] / 1e9 for m in a], rtol=0, atol=1e-6)
    np.testing.assert_allclose(odom.time_s, [m[1] / 1e9 for m in b], rtol=0, atol=1e-6)
    np.testing.assert_allclose(data.values("odom", "gyro"), np.degrees([m[2] for m in b]), rtol=1e-15)
    assert odom.sample_rate_hz == pytest.approx(50.0, rel=1e-6) and imu.sample_rate_hz == pytest.approx(100.0, rel=1e-6)
    assert data.axes("odom", "accel") == ("x", "y", "z") and data.sha256 == imu.sha256
    with pytest.raises(AttributeError):
        data.time_s  # no one time base: code that needs one fails rather than mixing clocks
    one, _ = read(path, lay, devices=["odom"])  # one device, one clock: a RunData as before
    only = read_parts(path, lay, devices=["odom"])
    assert not isinstance(only, RunParts)
    np.testing.assert_array_equal(only.time_s, one.time_s)
    single = read_parts(path, layout(tmp_path, 'topic = "/imu/a"'))
    assert not isinstance(single, RunParts) and len(single) == 30


def test_two_topics_of_one_bag_are_two_cache_entries(tmp_path):
    from imuchar_helpers.io.cache import cached_run
    from imuchar_helpers.io.recording import read_parts

    path = write_bag(tmp_path / "run.bag", {"/imu/a": messages(30, fs=100.0), "/imu/b": messages(12, fs=50.0)})
    lay = _two_device_layout(tmp_path, 'topic = "/imu/a"')
    root = tmp_path / "cache"

    def through_cache(path, layout, devices=None):
        return cached_run(path, layout, devices=devices, root=root)

    first = read_parts(path, lay, read=through_cache)
    assert len(list(root.rglob("meta.json"))) == 2
    again = read_parts(path, lay, read=through_cache)
    assert len(list(root.rglob("meta.json"))) == 2
    for device in ("imu", "odom"):
        np.testing.assert_array_equal(again.data_for(device).time_s, first.data_for(device).time_s)
        np.testing.assert_array_equal(again.values(device, "gyro"), first.values(device, "gyro"))
    assert len(again.data_for("odom")) == 12


@pytest.mark.parametrize("extra, column, pattern", [
    ('topic = "/imu/dta"', None, r"topic '/imu/dta' .* is not in the bag; did you mean '/imu/data'\?"),
    ("", "angular_velocity.w", r"column 'angular_velocity.w' .* is not a numeric field of /imu/data"),
    ("", "angular_velocity..x", r"column 'angular_velocity..x' is not a field path"),
])
def test_bad_keys_name_the_file_the_key_and_the_fix(tmp_path, extra, column, pattern):
    path = write_bag(tmp_path / "run.bag", {"/imu/data": messages(10)})
    lay = IMU_LAYOUT.format(extra=extra)
    if column:
        lay = lay.replace("angular_velocity.x", column)
    (tmp_path / "bad.toml").write_text(lay)
    with pytest.raises(ImucharError, match=pattern) as info:
        read(path, load_layout(tmp_path / "bad.toml"))
    assert "\n" not in str(info.value)


def test_not_a_bag(tmp_path):
    junk = tmp_path / "junk.bag"
    junk.write_bytes(b"#ROSBAG V2.0\nnot really")
    with pytest.raises(ImucharError, match=r"junk.bag: cannot be read as a ROS bag"):
        read(junk, layout(tmp_path))
    folder = tmp_path / "folder"
    folder.mkdir()
    with pytest.raises(ImucharError, match=r"not a ROS 2 bag \(no metadata.yaml"):
        read(folder, layout(tmp_path))
    loose = tmp_path / "loose.mcap"
    loose.write_bytes(b"\x89MCAP0\r\n")
    with pytest.raises(ImucharError, match=r"needs its bag's metadata.yaml beside it"):
        read(loose, layout(tmp_path))


# The real recordings (../shared/data/logformats/README.md): the same 13,964 Phidgets messages as a ROS 1 bag
# and as a ROS 2 MCAP bag, checked against rosbags' AnyReader read independently here.

def _independent(path):
    from rosbags.highlevel import AnyReader

    with AnyReader([path], default_typestore=get_typestore(Stores.ROS2_HUMBLE)) as reader:
        (connection,) = [c for c in reader.connections if c.topic == "/imu/data_raw"]
        rows = []
        for conn, _, raw in reader.messages(connections=[connection]):
            m = reader.deserialize(raw, conn.msgtype)
            rows.append([m.angular_velocity.x, m.angular_velocity.y, m.angular_velocity.z,
                         m.linear_acceleration.x, m.linear_acceleration.y, m.linear_acceleration.z])
    return np.array(rows)


@pytest.mark.shared
@pytest.mark.parametrize("name", ["phidgets_imu_upside_down.bag", "ros2_mcap_phidgets_upside_down"])
@pytest.mark.slow
def test_real_bag_bias_and_std_match_rosbags_own_read(shared_data, tmp_path, name):
    path = shared_data / "logformats" / name
    if not path.exists():
        pytest.skip(f"{path} not found")
    run, caught = read(path, layout(tmp_path, 'topic = "/imu/data_raw"'))
    assert len(run) == 13_964 and not caught
    reference = _independent(path)
    expected_bias = np.concatenate([np.degrees(reference[:, :3].mean(axis=0)), reference[:, 3:].mean(axis=0)])
    expected_std = np.concatenate([np.degrees(reference[:, :3].std(axis=0, ddof=1)),
                                   reference[:, 3:].std(axis=0, ddof=1)])
    table = bias_std_table(run.channels)
    np.testing.assert_allclose(table["bias"].to_numpy(), expected_bias, rtol=1e-9)
    np.testing.assert_allclose(table["std"].to_numpy(), expected_std, rtol=1e-9)
    # README: upside down, accel z about -9.88 m/s^2; 250 Hz with about 96 samples missing and no stamp out of order.
    assert -9.95 < table.loc[("imu", "accel", "z"), "bias"] < -9.8
    comparison = clock_comparison(run.time_s, run.clocks["receive time"])
    assert comparison.n_out_of_order == 0 and 90 <= comparison.missing_clock <= 100
    assert math.isclose(float(np.median(np.diff(run.time_s))), 0.004, rel_tol=1e-3)


@pytest.mark.shared
@pytest.mark.slow
def test_real_ros1_and_ros2_bags_read_the_same(shared_data, tmp_path):
    folder = shared_data / "logformats"
    if not (folder / "phidgets_imu_upside_down.bag").exists():
        pytest.skip("logformats not found")
    lay = layout(tmp_path)  # the only Imu topic is picked (the bag also has /imu/mag)
    one, _ = read(folder / "phidgets_imu_upside_down.bag", lay)
    two, _ = read(folder / "ros2_mcap_phidgets_upside_down" / "ros2_mcap_phidgets_upside_down.mcap", lay)
    np.testing.assert_array_equal(one.time_s, two.time_s)
    np.testing.assert_array_equal(one.channels.to_numpy(), two.channels.to_numpy())
