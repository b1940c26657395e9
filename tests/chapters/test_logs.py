"""A robot's own logs: the still part found and cut, short records, exports that know their source,
several IMUs in one bag, and make quick's files (issue 20).
"""

from __future__ import annotations

import json
import sys
import tomllib
from pathlib import Path

import numpy as np
import pytest

from imuchar_helpers.chapters.context import load_chapter_still
from imuchar_helpers.errors import ImucharError
from imuchar_helpers.units import STANDARD_GRAVITY_M_S2 as G

from conftest import ULOG_COMBINED_LAYOUT

LAYOUT = ('[layout]\n[time]\ncolumn = "t_s"\nunit = "s"\n\n[devices.imu.gyro]\ncolumns = ["gx", "gy", "gz"]\nunit = '
          '"deg/s"\n\n[devices.imu.accel]\ncolumns = ["ax", "ay", "az"]\nunit = "m/s^2"\n')
BIAS = (0.3, -0.2, 0.5)
NOISE = 0.1  # deg/s per sample


def _write(folder: Path, seconds: float, fs: float, *, motion=None, seed: int = 0, name: str = "rec.csv") -> Path:
    """A still IMU (gyro bias BIAS, white noise NOISE) with ``motion(t, gyro, accel)`` added in place."""
    rng = np.random.default_rng(seed)
    n = int(seconds * fs)
    t = np.arange(n) / fs
    gyro = np.array(BIAS) + NOISE * rng.standard_normal((n, 3))
    accel = np.array([0.05, -0.03, G]) + 0.01 * rng.standard_normal((n, 3))
    if motion is not None:
        motion(t, gyro, accel)
    table = np.column_stack([t, gyro, accel])
    path = folder / name
    np.savetxt(path, table, delimiter=",", header="t_s,gx,gy,gz,ax,ay,az", comments="", fmt="%.9g")
    return path


def _manifest(folder: Path, csv: Path, extra: str = "", layout: str = LAYOUT) -> Path:
    (folder / "layout.toml").write_text(layout)
    manifest = folder / "runs.toml"
    manifest.write_text(f'[[runs]]\nid = "r"\ncsv = {json.dumps(str(csv))}\nlayout = "layout.toml"\nkind = '
                        f'"static"\n{extra}\n')
    return manifest


def _turn(t, gyro, accel):  # a hand turn about z from 40 s to 55 s, and a wobble of the accelerometer with it
    moving = (t >= 40.0) & (t < 55.0)
    gyro[:, 2] += 25.0 * np.sin(np.pi * (t - 40.0) / 15.0) * moving
    accel[:, 0] += 0.3 * np.sin(2 * np.pi * 1.5 * t) * moving


def test_auto_still_cuts_chapter_one_to_the_still_spans_and_chapter_two_to_the_longest(tmp_path):
    csv = _write(tmp_path, 120.0, 100.0, motion=_turn)
    manifest = _manifest(tmp_path, csv, 'still = "auto"')
    run, _, data, warnings, selection = load_chapter_still(manifest, "r", "01_static_bias")
    assert len(selection.spans_s) == 2
    (a0, b0), (a1, b1) = selection.spans_s
    assert abs(a0) <= 1.0 and abs(b0 - 40.0) <= 1.0 and abs(a1 - 55.0) <= 1.0 and abs(b1 - 120.0) <= 1.0
    assert any("the record moves in" in w and "the chapters use" in w for w in warnings)
    from imuchar_helpers.chapters.context import ChapterContext

    ctx = ChapterContext("01_static_bias", run, None, data, None, warnings, still=selection)
    still = ctx.still_data
    n = len(still)
    for axis, bias in zip("xyz", BIAS):  # the still part's bias, within its interval of the truth
        mean = float(still.channels["imu"]["gyro"][axis].mean())
        assert abs(mean - bias) < 4 * NOISE / np.sqrt(n)
    assert ctx.excluded_s and abs(ctx.excluded_s[0][0] - 40.0) <= 1.0
    # the whole record's z mean is pulled by the turn: the cut is what makes chapter 1 right
    assert abs(float(data.channels["imu"]["gyro"]["z"].mean()) - BIAS[2]) > 1.0
    _, _, cut, _, _ = load_chapter_still(manifest, "r", "02_allan_variance")
    assert abs(float(cut.time_s[0] - data.time_s[0]) - a1) < 0.02 and len(cut) == pytest.approx((b1 - a1) * 100, abs=2)


def test_still_all_warns_and_uses_everything_and_explicit_spans_cut(tmp_path):
    csv = _write(tmp_path, 120.0, 100.0, motion=_turn)
    manifest = _manifest(tmp_path, csv)
    _, _, data, warnings, selection = load_chapter_still(manifest, "r", "01_static_bias")
    assert selection.whole and any('set still = "auto"' in w for w in warnings)
    manifest = _manifest(tmp_path, csv, "still = [[60, 110]]")
    _, _, data, _, selection = load_chapter_still(manifest, "r", "02_allan_variance")
    assert len(data) == pytest.approx(5001, abs=2)
    manifest = _manifest(tmp_path, csv, "still = [[130, 140]]")
    with pytest.raises(ImucharError,
                       match=r"span 1 of the run's 'still', \[130, 140\] s, starts after the record ends"):
        load_chapter_still(manifest, "r", "01_static_bias")


def test_a_translation_with_vibration_and_a_record_moving_throughout(tmp_path):
    def translate(t, gyro, accel):
        push = (t >= 30.0) & (t < 45.0)
        accel[:, 1] += push * (1.0 * np.sin(2 * np.pi * (t - 30.0) / 15.0) + 2.0 * np.sin(2 * np.pi * 23.0 * t))

    manifest = _manifest(tmp_path, _write(tmp_path, 100.0, 100.0, motion=translate), 'still = "auto"')
    _, _, _, warnings, selection = load_chapter_still(manifest, "r", "01_static_bias")
    assert [round(a) for span in selection.spans_s for a in span] == pytest.approx([0, 30, 45, 100], abs=1)
    assert any("accel vibration" in w for w in warnings)

    def swing(t, gyro, accel):
        gyro[:, 2] += 10.0 * np.sin(2 * np.pi * 0.4 * t)

    manifest = _manifest(tmp_path, _write(tmp_path, 100.0, 100.0, motion=swing, name="swing.csv"), 'still = "auto"')
    _, _, _, warnings, selection = load_chapter_still(manifest, "r", "01_static_bias")
    assert selection.whole and any("no still span found" in w for w in warnings)
    assert "found no still span" in selection.why


def test_thresholds_from_the_layout_and_the_manifest(tmp_path):
    def slow(t, gyro, accel):
        gyro[:, 0] += 0.8 * ((t > 20) & (t < 30))

    csv = _write(tmp_path, 60.0, 100.0, motion=slow)
    manifest = _manifest(tmp_path, csv, 'still = "auto"')
    assert load_chapter_still(manifest, "r", "01_static_bias")[4].whole
    manifest = _manifest(tmp_path, csv, 'still = "auto"', layout=LAYOUT + "\n[stillness]\ngyro_rate_deg_s = 0.4\n")
    assert len(load_chapter_still(manifest, "r", "01_static_bias")[4].spans_s) == 2
    manifest = _manifest(tmp_path, csv, 'still = "auto"\nstillness = { gyro_rate_deg_s = 2.0 }',
                         layout=LAYOUT + "\n[stillness]\ngyro_rate_deg_s = 0.4\n")  # the manifest wins
    assert load_chapter_still(manifest, "r", "01_static_bias")[4].whole


@pytest.mark.shared
@pytest.mark.slow
def test_still_spans_cut_the_real_ulog(shared_data, tmp_path):
    path = shared_data / "logformats" / "pyulog_sample.ulg"
    if not path.exists():
        pytest.skip(f"{path} not found")
    layout = ULOG_COMBINED_LAYOUT.format(device="px4", extra='topic = "sensor_combined"')
    manifest = _manifest(tmp_path, path, "still = [[7, 68]]", layout=layout)
    _, _, data, warnings, selection = load_chapter_still(manifest, "r", "02_allan_variance")
    assert 60.5 < float(data.time_s[-1] - data.time_s[0]) <= 61.0
    assert float(np.std(data.channels["px4"]["gyro"]["x"])) < 0.1  # deg/s: still (the whole record's is 15.9)
    manifest = _manifest(tmp_path, path, 'still = "auto"', layout=layout)
    _, _, data, _, selection = load_chapter_still(manifest, "r", "02_allan_variance")
    assert abs(selection.longest_s[0] - 7.0) <= 1.0


# --------------------------------------------------------------------------- short records


@pytest.mark.slow
def test_a_sixty_second_log_gets_n_with_its_interval_and_says_what_it_cannot_resolve():
    from imuchar_helpers.chapters import allan as ar
    from imuchar_helpers.chapters.short_record import banner_markdown

    fs, n = 200.0, 12_000  # 60 s at 200 Hz
    rng = np.random.default_rng(11)
    N = 0.01  # deg/√s
    values = N * np.sqrt(fs) * rng.standard_normal((n, 3))
    analysis = ar.analyse_sensor(np.arange(n) / fs, values, device="imu", sensor="gyro")
    for terms in analysis.selected:
        term = terms["N"]
        assert term.resolved and abs(np.log(term.value / N)) <= 1.5 * np.log(term.upper / term.lower)
        assert term.upper / term.lower < 1.2
        for symbol in "BKR":
            other = terms[symbol]
            assert not other.resolved and "60 s record does not resolve" in other.reason
            assert "would resolve" in other.reason or "hours" in other.reason
    assert "Short record (60 s)" in banner_markdown(60.0, fs) and banner_markdown(3600.0, fs) == ""
    header = ar.export_header("r", [analysis], what="x")
    assert any(line.startswith("SHORT RECORD (60 s)") for line in header)


def test_the_record_that_would_resolve_a_random_walk_follows_the_whittle_bound():
    from imuchar_helpers.analysis.noise_model import precision_limit
    from imuchar_helpers.chapters.short_record import PRECISION, record_to_resolve_s

    T = record_to_resolve_s("K", 1e-4, N=0.005, fs=200.0, duration_s=60.0)
    assert precision_limit(int(T * 200), 200.0, N=0.005, K=1e-4)["K"] <= PRECISION * 1.01
    assert precision_limit(int(0.9 * T * 200), 200.0, N=0.005, K=1e-4)["K"] > PRECISION


# --------------------------------------------------------------------------- exports know their source


@pytest.mark.slow
def test_nominal_rate_and_the_kalibr_topic():
    from imuchar_helpers.analysis.timing import nominal_rate_hz
    from imuchar_helpers.chapters import allan as ar

    fs = 250.0
    t = np.arange(15_000) / fs
    t = np.delete(t, np.arange(100, 15_000, 97))  # dropouts: the mean rate falls to 247.4 Hz
    assert nominal_rate_hz(t) == 250.0 and (len(t) - 1) / (t[-1] - t[0]) < 248.0
    rng = np.random.default_rng(1)
    # one axis per sensor: the export's header is the same at any number of axes, and each axis costs a model fit
    def record(sensor):
        return 0.05 * rng.standard_normal((t.size, 1)) + (9.8 if sensor == "accel" else 0.0)

    analyses = {("imu", s): ar.analyse_sensor(t, record(s), device="imu", sensor=s, axes=("z",))
                for s in ("gyro", "accel")}
    files = ar.device_exports("r", "imu", analyses, constant_bias={"gyro": np.zeros(1), "accel": np.array([9.8])},
                              rostopic="/imu/data_raw", nominal_rate_hz=nominal_rate_hz(t))
    text = files["exports/imu_imu.yaml"]
    assert "\nrostopic: /imu/data_raw\n" in text
    line = next(line for line in text.splitlines() if line.startswith("update_rate:"))
    assert line.startswith("update_rate: 250  # [Hz] nominal") and "measured mean 247." in line


@pytest.mark.shared
def test_a_bag_export_names_its_topic(shared_data, tmp_path):
    from imuchar_helpers.chapters.context import ChapterContext
    from imuchar_helpers.io.layout import load_layout

    path = shared_data / "logformats" / "phidgets_imu_upside_down.bag"
    if not path.exists():
        pytest.skip(f"{path} not found")
    from conftest import ROSBAG_IMU_LAYOUT

    (tmp_path / "l.toml").write_text(ROSBAG_IMU_LAYOUT.format(device="imu", extra=""))
    (tmp_path / "o.toml").write_text(ROSBAG_IMU_LAYOUT.format(device="imu", extra='ros_topic = "/imu0/raw"'))
    run = type("R", (), {"csv": path})()
    ctx = ChapterContext("02_allan_variance", run, load_layout(tmp_path / "l.toml"), None, None, ())
    assert ctx.ros_topic("imu") == "/imu/data_raw"
    ctx = ChapterContext("02_allan_variance", run, load_layout(tmp_path / "o.toml"), None, None, ())
    assert ctx.ros_topic("imu") == "/imu0/raw"


# --------------------------------------------------------------------------- several IMUs in one bag, make quick


def _two_topic_bag(folder: Path) -> Path:
    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "io"))
    from test_rosbag import messages, write_bag

    return write_bag(folder / "two.bag", {"/imu/data": messages(4000, fs=100.0, seed=1),
                                          "/odom/imu": messages(2000, fs=50.0, seed=2, t0=1_700_000_000_003_000_000)})


@pytest.mark.slow
def test_a_bag_with_two_imu_topics_is_one_run_with_both_devices_each_on_its_own_clock(tmp_path):
    pytest.importorskip("rosbags")
    from imuchar_helpers.chapters import static as st
    from imuchar_helpers.chapters.quick import prepare
    from imuchar_helpers.io.layout import load_layout
    from imuchar_helpers.io.manifest import load_manifest
    from imuchar_helpers.io.recording import read_parts, read_recording
    from imuchar_helpers.io.records import RunParts

    bag = _two_topic_bag(tmp_path)
    manifest = prepare(bag, tmp_path / "quick", echo=lambda line: None)
    (run,) = load_manifest(manifest)  # one run, both devices
    assert (run.id, run.devices, run.still) == ("two", None, "auto")
    assert run.chapters == ("01_static_bias", "02_allan_variance")  # 40 s on both clocks
    layout = load_layout(run.layout)
    assert layout.device_topics == {"imu": "/imu/data", "odom": "/odom/imu"} and layout.topic is None
    assert layout.clock_groups() == (("imu",), ("odom",))
    data = read_parts(bag, layout)
    assert isinstance(data, RunParts) and data.devices == ("imu", "odom")
    imu, odom = data.data_for("imu"), data.data_for("odom")
    assert (len(imu), len(odom)) == (4000, 2000)
    assert imu.sample_rate_hz == pytest.approx(100.0, rel=1e-9) and odom.sample_rate_hz == pytest.approx(50.0, rel=1e-9)
    # each device keeps its own header stamps: never resampled onto the other's
    np.testing.assert_allclose(odom.time_s - odom.time_s[0], np.arange(2000) / 50.0, rtol=0, atol=1e-6)
    assert odom.time_s[0] - imu.time_s[0] == pytest.approx(0.003, abs=1e-6)
    with pytest.raises(ImucharError, match=r"different topics \(imu on /imu/data, odom on /odom/imu\).*read_parts"):
        read_recording(bag, layout)
    cache = tmp_path / "cache"
    _, _, data, warnings, stills = load_chapter_still(manifest, "two", "01_static_bias", cache_dir=cache)
    assert isinstance(data, RunParts) and len(stills) == 2 and all(s.mode == "auto" for s in stills)
    assert [round(p.sample_rate_hz) for p in data.parts] == [100, 50]
    assert len([m for m in cache.rglob("meta.json")]) == 2  # one cache entry per clock
    again = load_chapter_still(manifest, "two", "01_static_bias", cache_dir=cache)[2]
    np.testing.assert_array_equal(again.data_for("odom").time_s, data.data_for("odom").time_s)
    timings = st.timing_parts(data)
    metrics = st.timing_metrics(timings)
    assert [p["devices"] for p in metrics["clock_parts"]] == [["imu"], ["odom"]]
    assert metrics["clock_parts"][1]["timing"]["n_samples"] == 2000 and metrics["sample_rate_hz"] == imu.sample_rate_hz
    table, devices, shown = st.bias_std_part(data)
    assert list(shown.columns) == ["imu", "odom"]  # chapter 1's devices side by side
    assert table.loc[("imu", "gyro", "x"), "n"] == 4000 and table.loc[("odom", "gyro", "x"), "n"] == 2000
    names = [name for name, *_ in st.clock_parts(data)]
    assert names == ["receive time (imu)", "receive time (odom)"]
    # an earlier make quick's runs of this bag, one per device, are replaced by the one run, not kept beside it
    earlier = manifest.read_text().replace('id = "two"', 'id = "two-imu"\ndevices = ["imu"]')
    manifest.write_text(earlier + earlier.replace('"two-imu"', '"two-odom"').replace('["imu"]', '["odom"]'))
    assert [r.id for r in load_manifest(manifest)] == ["two-imu", "two-odom"]
    assert [r.id for r in load_manifest(prepare(bag, tmp_path / "quick", echo=lambda line: None))] == ["two"]


@pytest.mark.slow
def test_the_devices_of_a_two_topic_bag_are_analysed_side_by_side_in_chapter_two(tmp_path):
    pytest.importorskip("rosbags")
    from imuchar_helpers.chapters import allan as ar
    from imuchar_helpers.chapters.quick import prepare
    from imuchar_helpers.io.records import RunParts

    manifest = prepare(_two_topic_bag(tmp_path), tmp_path / "quick", echo=lambda line: None)
    _, _, data, _, _ = load_chapter_still(manifest, "two", "02_allan_variance")
    assert isinstance(data, RunParts)
    cleaning = ar.clean_run(data, robust=True)
    assert isinstance(cleaning.data, RunParts) and set(k[0] for k in cleaning.reports) == {"imu", "odom"}
    analyses = ar.analyse_run(data, taus="octave")
    assert analyses[("imu", "gyro")].fs_hz == pytest.approx(100.0, rel=1e-6)
    assert analyses[("odom", "gyro")].fs_hz == pytest.approx(50.0, rel=1e-6)
    terms = ar.terms_table(analyses, "gyro")  # the devices side by side
    assert set(terms.index.get_level_values(0)) == {"imu", "odom"}
    check = ar.std_arw_check(analyses, data)
    assert set(check["device"]) == {"imu", "odom"}


def _turning_bag(folder: Path, seconds: int = 60) -> Path:
    """Two IMUs: /imu/data (100 Hz) is turned by hand from 20 s to 30 s; /odom/imu (50 Hz) stays still."""
    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "io"))
    from test_rosbag import messages, write_bag

    turned = []
    for receive, stamp, gyro, accel in messages(100 * seconds, fs=100.0, seed=3):
        t = (stamp - 1_700_000_000_000_000_000) / 1e9
        z = gyro[2] + (0.5 * np.sin(np.pi * (t - 20.0) / 10.0) if 20.0 <= t < 30.0 else 0.0)
        turned.append((receive, stamp, (gyro[0], gyro[1], z), accel))
    return write_bag(folder / "turn.bag", {"/imu/data": turned, "/odom/imu": messages(50 * seconds, fs=50.0, seed=4)})


@pytest.mark.slow
def test_each_clock_of_a_run_gets_its_own_still_spans_cut_and_warning(tmp_path):
    pytest.importorskip("rosbags")
    from imuchar_helpers.chapters.context import ChapterContext
    from imuchar_helpers.chapters.quick import prepare

    lines = []
    manifest = prepare(_turning_bag(tmp_path), tmp_path / "quick", echo=lines.append)
    assert any("device imu (topic /imu/data, its own clock)" in line for line in lines)
    run, layout, data, warnings, (imu, odom) = load_chapter_still(manifest, "turn", "01_static_bias")
    assert len(imu.spans_s) == 2 and odom.whole and not odom.stillness.moves
    (a0, b0), (a1, b1) = imu.spans_s
    assert abs(b0 - 20.0) <= 1.0 and abs(a1 - 30.0) <= 1.0
    moving = [w for w in warnings if "the record moves in" in w]
    assert len(moving) == 1 and "turn.bag (imu)" in moving[0]  # the warning names the device that moves
    ctx = ChapterContext("01_static_bias", run, layout, data, None, warnings, stills=(imu, odom))
    still = ctx.still_data
    assert len(still.data_for("odom")) == 3000 and len(still.data_for("imu")) < 6000 - 900
    assert ctx.excluded_for("odom") == () and abs(ctx.excluded_for("imu")[0][0] - 20.0) <= 1.0
    assert ctx.still_for("odom") is odom
    banner = ctx.banner().data
    assert "each on its own clock: imu at 100 Hz" in banner and "odom at 50 Hz" in banner
    assert "**Still part\\.** imu\\: still" in banner and "**Still part\\.** odom\\: still" in banner  # each its own
    from imuchar_helpers.chapters.context import still_metrics

    metrics = still_metrics(ctx)
    assert set(metrics["by_device"]) == {"imu", "odom"} and metrics["by_device"]["odom"]["used_s"] == pytest.approx(
        odom.duration_s)
    # imu's longest still span (29.5 s) is too short for chapter 2, odom's 60 s is not: the run gets what both allow
    assert run.chapters == ("01_static_bias",)
    with pytest.raises(ImucharError, match=r"turn.bag \(imu\): the record \(its longest still span, 30.5–60.0 s\)"):
        load_chapter_still(manifest, "turn", "02_allan_variance")


@pytest.mark.slow
def test_chapter_two_cuts_each_clock_to_its_own_longest_still_span(tmp_path):
    pytest.importorskip("rosbags")
    from imuchar_helpers.chapters.quick import prepare

    manifest = prepare(_turning_bag(tmp_path, 75), tmp_path / "quick", echo=lambda line: None)
    _, _, data, _, (imu, _) = load_chapter_still(manifest, "turn", "01_static_bias")
    _, _, cut, _, _ = load_chapter_still(manifest, "turn", "02_allan_variance")  # the longest span, per clock
    a1 = imu.spans_s[-1][0]
    assert abs(float(cut.data_for("imu").time_s[0] - data.data_for("imu").time_s[0]) - a1) < 0.02
    assert len(cut.data_for("odom")) == 50 * 75 and len(cut.data_for("imu")) < 100 * (75 - 29)


def test_a_vibration_run_on_two_clocks_is_refused_naming_the_fix(tmp_path):
    pytest.importorskip("rosbags")
    from imuchar_helpers.chapters.quick import prepare

    manifest = prepare(_two_topic_bag(tmp_path), tmp_path / "quick", echo=lambda line: None)
    entry = {"id": "two", "csv": str(tmp_path / "two.bag"), "layout": "two.layout.toml", "kind": "sine"}
    manifest.write_text("[[runs]]\n" + "".join(f"{key} = {json.dumps(value)}\n" for key, value in entry.items()))
    with pytest.raises(ImucharError, match=r"run 'two' is a sine run whose devices are on 2 clocks .*imu; odom.*"
                                           r"devices = \[\"...\"\]"):
        load_chapter_still(manifest, "two", "03_sine_sweep")


def test_quick_keeps_earlier_runs_and_quotes_every_name(tmp_path):
    from imuchar_helpers.chapters.quick import prepare

    out = tmp_path / "quick"
    first = _write(tmp_path, 20.0, 50.0, name="first.csv")
    prepare(first, out, echo=lambda line: None)
    odd_dir = tmp_path / 'odd\nid = "injected"'
    odd_dir.mkdir()
    second = _write(odd_dir, 20.0, 50.0, name='two"\nkind = "sine".csv')
    lines = []
    manifest = prepare(second, out, echo=lines.append)
    document = tomllib.loads(manifest.read_text())
    assert [r["id"] for r in document["runs"]] == ["first", "two_kind_sine"]
    assert all(set(r) == {"id", "title", "csv", "layout", "kind", "chapters"} for r in document["runs"])
    assert document["runs"][1]["csv"] == str(second.resolve()) and document["runs"][1]["kind"] == "static"
    printed = "\n".join(lines).splitlines()  # the names cannot start a line of their own in what is printed either
    assert not any(line.startswith(('kind = "sine"', 'id = "injected"')) for line in printed)
    layout = tomllib.loads((out / "two_kind_sine.layout.toml").read_text())
    assert set(layout) == {"layout", "time", "devices"}
    first.unlink()  # a quick run whose recording is gone is dropped
    third = _write(tmp_path, 20.0, 50.0, name="third.csv")
    document = tomllib.loads(prepare(third, out, echo=lambda line: None).read_text())
    assert [r["id"] for r in document["runs"]] == ["two_kind_sine", "third"]


@pytest.mark.parametrize("name, expected", [("_imu.csv", "imu"), ("Ü.csv", "U"), ("index.csv", "index-run"),
                                            ("a b;c.csv.gz", "a_b_c"), (".hidden.bag",
                                                                        "hidden"), ("日本.csv", "recording"),
                                            ("x" * 240 + ".csv", "x" * 60)])
def test_run_ids_are_valid_for_any_file_name(tmp_path, name, expected):
    from imuchar_helpers.chapters.quick import run_id_for
    from imuchar_helpers.io.manifest import check_run_id

    assert check_run_id(run_id_for(tmp_path / name), source="t") == expected


def test_a_long_file_name_ends_in_one_line(tmp_path):
    from imuchar_helpers.chapters.quick import main

    folder = tmp_path / ("d" * 200)
    folder.mkdir()
    csv = _write(folder, 20.0, 50.0, name="y" * 240 + ".csv")
    assert main([str(csv), "--out", str(tmp_path / "quick")]) == 0
    assert (tmp_path / "quick" / ("y" * 60 + ".layout.toml")).is_file()
    assert main([str(tmp_path / ("z" * 300 + ".csv")), "--out", str(tmp_path / "quick")]) == 2


def test_the_disagreement_sentence_needs_a_difference_its_intervals_and_the_methods_cannot_explain():
    from imuchar_helpers.chapters.allan import values_differ

    # the replica's Epson gyro x: 0.157 [0.156, 0.157] against 0.155 [0.155, 0.156] deg/√h, 1.3 % apart: not a
    # disagreement
    assert not values_differ(0.157, (0.156, 0.157), 0.155, (0.155, 0.156))
    assert not values_differ(0.0229, (0.0228, 0.0229), 0.0228, (0.0227, 0.0228))
    assert values_differ(0.20, (0.19, 0.21), 0.15, (0.14, 0.16))  # 29 % apart, intervals of ±5 %
    assert not values_differ(0.20, (0.10, 0.40), 0.15, (0.08, 0.30))  # 29 % apart, but wide intervals


@pytest.mark.parametrize("n_axes", [1, 2, 3])
@pytest.mark.slow
def test_allan_figures_fit_their_titles_and_legends_at_one_two_or_three_axes(n_axes):
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    from imuchar_helpers.chapters import allan as ar
    from imuchar_helpers.plotting.allan import plot_allan, plot_noise_model

    fs, n = 50.0, 20_000
    values = 0.02 * np.random.default_rng(n_axes).standard_normal((n, n_axes))
    a = ar.analyse_sensor(np.arange(n) / fs, values, device="fog", sensor="gyro", axes=("x", "y", "z")[:n_axes])
    analyses = {("fog", "gyro"): a}
    title = "Overlapping Allan deviation, gyro, run a-single-axis-fog-with-a-long-run-name"
    figures = [plot_allan(ar.results_by_device(analyses, "gyro"), channel_names=a.axes,
                          terms_by_device=ar.terms_by_device(analyses, "gyro"), unit=ar.PLOT_UNIT["gyro"], title=title),
               plot_noise_model([a.axis(i) for i in range(n_axes)], a.model, a.bound, axes=a.axes, kind="gyro",
                                resolved=[a.resolved(i) for i in range(n_axes)], unit=ar.PLOT_UNIT["gyro"],
                                title=title)]
    for fig in figures:
        canvas = FigureCanvasAgg(fig)
        canvas.draw()
        renderer = canvas.get_renderer()
        frame = fig.bbox
        for artist in [*fig.legends, fig._suptitle]:
            box = artist.get_window_extent(renderer)
            assert box.x0 >= frame.x0 - 1 and box.x1 <= frame.x1 + 1, (type(artist).__name__, box, frame)


@pytest.mark.notebook
def test_chapter_two_builds_on_a_sixty_second_log_and_says_so(tmp_path):
    from imuchar_helpers.pipeline.execute import run_chapter

    csv = _write(tmp_path, 60.0, 200.0, seed=5)
    manifest = _manifest(tmp_path, csv, 'still = "auto"\nchapters = ["02_allan_variance"]')
    out = tmp_path / "reports"
    assert run_chapter(manifest, out, "r", "02_allan_variance")
    metrics = json.loads((out / "r" / "metrics" / "02_allan_variance.json").read_text())
    N = NOISE / np.sqrt(200.0) * 60.0  # deg/√h
    for axis in "xyz":
        entry = metrics["devices"]["imu"]["gyro"][axis]
        arw = entry["arw_deg_rt_hr"]  # a 68 % interval: the truth within three of its half-widths
        assert abs(np.log(arw["value"] / N)) <= 3 * np.log(arw["upper"] / arw["lower"]) / 2
        assert arw["upper"] / arw["lower"] < 1.2
        assert entry["bias_instability_deg_hr"]["value"] is None
        assert "60 s record does not resolve" in entry["rrw_deg_hr_rt_hr"]["reason"]
    page = (out / "r" / "02_allan_variance.html").read_text()
    assert "Short record (60 s)" in page and "ImucharWarning" not in page
    kalibr = (out / "r" / "exports" / "imu_imu.yaml").read_text()
    assert "# SHORT RECORD (60 s)" in kalibr and "update_rate: 200  # [Hz] nominal" in kalibr


# --------------------------------------------------------------------------- several IMUs in one PX4 log


@pytest.mark.slow
@pytest.mark.notebook
def test_a_px4_log_with_two_imus_builds_chapters_one_and_two_with_every_device_side_by_side(tmp_path):
    pytest.importorskip("pyulog")
    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "io"))
    from imuchar_helpers.chapters.quick import prepare
    from imuchar_helpers.io.manifest import load_manifest
    from imuchar_helpers.pipeline.execute import run_chapter

    from test_ulog import four_sensor_log

    lines = []  # IMU 0 at 200 Hz (gyro noise 1e-3 rad/s, accel 1e-2 m/s²), IMU 1 at 100 Hz with three times both
    manifest = prepare(four_sensor_log(tmp_path, seconds=70.0), tmp_path / "quick", echo=lines.append)
    assert any("device gyro1 (topic sensor_gyro instance 1, its own clock)" in line for line in lines)
    (run,) = load_manifest(manifest)
    assert (run.devices, run.still, run.chapters) == (None, "auto", ("01_static_bias", "02_allan_variance"))
    out = tmp_path / "reports"
    for chapter in run.chapters:
        assert run_chapter(manifest, out, run.id, chapter)
    static = json.loads((out / run.id / "metrics" / "01_static_bias.json").read_text())
    parts = static["clock_parts"]
    assert [(p["devices"], p["timing"]["n_samples"]) for p in parts] == [(["gyro0"], 14000), (["gyro1"], 7000),
                                                                          (["accel0"], 14000), (["accel1"], 7000)]
    devices = static["devices"]
    for device, noise in (("gyro0", 1e-3), ("gyro1", 3e-3)):
        stds = [devices[device]["gyro"][axis]["std_deg_s"] for axis in "xyz"]
        np.testing.assert_allclose(stds, np.degrees(noise), rtol=0.05)
    for device, noise in (("accel0", 1e-2), ("accel1", 3e-2)):
        stds = [devices[device]["accel"][axis]["std_m_s2"] for axis in "xyz"]
        np.testing.assert_allclose(stds, noise, rtol=0.05)
    allan = json.loads((out / run.id / "metrics" / "02_allan_variance.json").read_text())
    assert set(allan["devices"]) == {"gyro0", "gyro1", "accel0", "accel1"}
    for device, noise, fs in (("gyro0", 1e-3, 200.0), ("gyro1", 3e-3, 100.0)):
        N = np.degrees(noise) / np.sqrt(fs) * 60.0  # deg/√h, each IMU on its own rate
        for axis in "xyz":
            arw = allan["devices"][device]["gyro"][axis]["arw_deg_rt_hr"]
            assert abs(np.log(arw["value"] / N)) <= 3 * np.log(arw["upper"] / arw["lower"]) / 2, (device, axis, arw)
    for chapter in run.chapters:
        page = (out / run.id / f"{chapter}.html").read_text()
        assert all(f"{device}" in page for device in ("gyro0", "gyro1", "accel0", "accel1"))
        assert "each on its own clock: gyro0 at 200 Hz" in page and "ImucharWarning" not in page


@pytest.mark.slow
def test_a_px4_log_with_two_imus_gets_the_gyro_model_on_its_gyros_clocks(tmp_path):
    pytest.importorskip("pyulog")
    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "io"))
    from imuchar_helpers.chapters.context import load_chapter_still
    from imuchar_helpers.chapters.quick import allowed_by_every_clock, prepare
    from imuchar_helpers.io.manifest import load_manifest

    from test_ulog import four_sensor_log

    lines = []
    # 610 s (the gyro model needs 600 s) at a tenth of the rates: the clocks, not the samples, are what is tested
    manifest = prepare(four_sensor_log(tmp_path, seconds=610.0, rates_hz=(20.0, 10.0)), tmp_path / "quick",
                       echo=lines.append)
    (run,) = load_manifest(manifest)
    assert run.chapters == ("01_static_bias", "02_allan_variance", "05_gyro_model"), lines
    _, _, data, _, stills = load_chapter_still(manifest, run.id, "05_gyro_model")
    assert data.devices == ("gyro0", "gyro1") and len(stills) == 2, "the accelerometers' clocks are left out"
    assert load_chapter_still(manifest, run.id, "02_allan_variance")[2].devices == ("gyro0", "gyro1", "accel0",
                                                                                  "accel1")
    static = ["01_static_bias", "02_allan_variance", "05_gyro_model"]
    assert allowed_by_every_clock([static, static[:2]], [True, False]) == static
    assert allowed_by_every_clock([static[:2], static], [True, True]) == static[:2], "every gyro's clock must allow it"
    assert allowed_by_every_clock([static[:2], static[:2]], [False, False]) == static[:2]
