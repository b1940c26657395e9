"""Chapter 1 on the real robotics logs (../shared/data/logformats): a ROS 1 bag, its ROS 2 MCAP copy and a PX4 ULog,
each through a layout and the manifest's chapters key; the numbers in metrics.json are those of the formats' own
libraries, and a bag's two clocks are compared.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from imuchar_helpers.pipeline.execute import run_chapter

from conftest import ROSBAG_IMU_LAYOUT, ULOG_COMBINED_LAYOUT

BAG_LAYOUT = ROSBAG_IMU_LAYOUT.format(device="phidgets", extra='topic = "/imu/data_raw"')
ULOG_LAYOUT = ULOG_COMBINED_LAYOUT.format(device="px4", extra='topic = "sensor_combined"')


def _reference_gyro(path):
    if path.suffix == ".ulg":
        from pyulog import ULog

        data = ULog(str(path)).get_dataset("sensor_combined").data
        return np.column_stack([data[f"gyro_rad[{i}]"] for i in range(3)]).astype(float)
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import Stores, get_typestore

    with AnyReader([path], default_typestore=get_typestore(Stores.ROS2_HUMBLE)) as reader:
        connections = [c for c in reader.connections if c.topic == "/imu/data_raw"]
        rows = [(m.angular_velocity.x, m.angular_velocity.y, m.angular_velocity.z)
                for m in (reader.deserialize(raw, c.msgtype) for c, _, raw in reader.messages(connections=connections))]
    return np.array(rows)


@pytest.mark.notebook
@pytest.mark.shared
@pytest.mark.parametrize("name, device", [("phidgets_imu_upside_down.bag", "phidgets"),
                                          ("ros2_mcap_phidgets_upside_down", "phidgets"),
                                          ("pyulog_sample.ulg", "px4")])
def test_static_chapter_on_real_logs(shared_data, tmp_path, name, device):
    path = shared_data / "logformats" / name
    if not path.exists():
        pytest.skip(f"{path} not found")
    (tmp_path / "layout.toml").write_text(BAG_LAYOUT if device == "phidgets" else ULOG_LAYOUT)
    manifest = tmp_path / "runs.toml"
    manifest.write_text(f'[[runs]]\nid = "real"\ncsv = {json.dumps(str(path))}\nlayout = "layout.toml"\nkind = '
                        '"static"\nchapters = ["01_static_bias"]\n')
    out = tmp_path / "reports"
    assert run_chapter(manifest, out, "real", "01_static_bias")
    metrics = json.loads((out / "real" / "metrics" / "01_static_bias.json").read_text())
    reference = _reference_gyro(path)
    for i, axis in enumerate("xyz"):
        entry = metrics["devices"][device]["gyro"][axis]
        assert entry["bias_deg_s"] == pytest.approx(np.degrees(reference[:, i].mean()), rel=1e-9)
        assert entry["std_deg_s"] == pytest.approx(np.degrees(reference[:, i].std(ddof=1)), rel=1e-9)
    if device == "phidgets":
        clocks = metrics["clocks"]["receive time"]
        assert (clocks["clock"] == "header stamp" and clocks["n_out_of_order"] == 0
                and 90 <= clocks["missing_clock"] <= 100)
    else:
        assert "clocks" not in metrics
        assert any("dropout" in w for w in metrics["input_warnings"])
