"""The vibration helpers on real shaker recordings (../shared/data/shaker_hrshm7).

A circuit board on an electromagnetic shaker driven by a 5 Hz sine at 0, 0.5
and 1.0 V (CC BY-SA 4.0, ARTS-Lab, "Dataset-7 Forced Vibration and Shock").
The files may not be copied into the project; these tests read them in place
and skip when the folder is absent.

The recordings carry two sampling rates: the ``time`` column steps by
0.000605 s (1653 Hz), the header gives 0.000586 s (1706 Hz) for the acquired
channels. The time-column rate puts the drive tone at 5.00 Hz; the header
rate puts the mains line at 60.00 Hz and the board's line at 600.0 Hz. Both
facts are checked below, so that whichever rate a chapter chooses, the
evidence for and against it is on record.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from imuchar_helpers.analysis.segmentation import find_segments
from imuchar_helpers.analysis.spectra import grms, peak_frequencies, welch_psd
from imuchar_helpers.errors import ImucharError, ImucharWarning
from imuchar_helpers.io.lvm import read_lvm

shared = pytest.mark.shared  # needs ../shared/data (the synthetic-file tests at the end do not)

SHAKER = Path(__file__).resolve().parents[2].parent / "shared" / "data" / "shaker_hrshm7"
DRIVES_V = (0.0, 0.5, 1.0)
FILES = {0.0: "amp8_impact0.0_vibration0.0.lvm", 0.5: "amp8_impact0.0_vibration0.5.lvm",
         1.0: "amp8_impact0.0_vibration1.lvm"}
HEADER_DT_S = 0.000586


def _path(drive_v: float) -> Path:
    path = SHAKER / FILES[drive_v]
    if not path.is_file():
        pytest.skip(f"shaker recording {path} is not available")
    return path


@pytest.fixture(scope="module")
def records():
    result = {}
    for drive in DRIVES_V:
        with pytest.warns(ImucharWarning, match="header Delta_X"):
            result[drive] = read_lvm(_path(drive))
    return result


@pytest.fixture(scope="module")
def header_rate_records():
    return {drive: read_lvm(_path(drive), fs_hz=1.0 / HEADER_DT_S) for drive in DRIVES_V}


def _line(record, channel, *, fmin, fmax, nperseg=None):
    psd = welch_psd(record.data[channel], record.fs_hz, nperseg=nperseg or len(record.data), unit="file unit")
    return peak_frequencies(psd, n=1, fmin=fmin, fmax=fmax)[0], psd


# ---------------------------------------------------------------- the reader


@shared
def test_reader_takes_the_rate_from_the_time_column(records):
    record = records[0.5]
    assert record.fs_source == "time column step"
    assert record.fs_hz == pytest.approx(1 / 0.000605, rel=1e-6)
    assert list(record.data.columns) == [
        "excitation_vibration", "excitation_shock", "excitation_composite", "accelerometer_base",
        "accelerometer_board",
    ]
    # the ragged tail (13216 commanded samples, 12376 times, 12375 acquired) is cut to full rows
    assert len(record.data) == 12_375 == record.time_s.size
    assert record.header_samples["excitation_vibration"] == 13_216
    assert record.header_delta_x["accelerometer_base"] == HEADER_DT_S
    assert record.header_delta_x["excitation_vibration"] == 0.000606
    assert record.time_s[-1] == pytest.approx(7.48627)
    assert record.to_dict()["fs_source"] == "time column step"


@shared
def test_user_rate_wins_and_is_reported(header_rate_records):
    record = header_rate_records[0.5]
    assert record.fs_source == "user override"
    assert record.fs_hz == pytest.approx(1706.48, abs=0.01)
    np.testing.assert_allclose(np.diff(record.time_s), HEADER_DT_S, rtol=1e-9)


@shared
def test_a_damaged_copy_names_file_and_line(tmp_path):
    lines = _path(0.5).read_text().splitlines()
    lines[30] = ",0.1,abc,0,0,0,0"
    damaged = tmp_path / "damaged.lvm"
    damaged.write_text("\n".join(lines))
    with pytest.raises(ImucharError, match=r"damaged.lvm line 31: column 'excitation_vibration' is not a number"):
        read_lvm(damaged)


# ---------------------------------------------------------------- spectra


@shared
def test_commanded_sine_has_the_analytic_rms(records):
    # the commanded channel is a pure sine of the drive amplitude: g_rms = A/√2
    for drive in (0.5, 1.0):
        psd = welch_psd(records[drive].data["excitation_vibration"], records[drive].fs_hz)
        assert grms(psd) == pytest.approx(drive / np.sqrt(2), rel=5e-3)


@pytest.mark.parametrize("drive", [0.5, 1.0])
@pytest.mark.parametrize("channel", ["accelerometer_base", "accelerometer_board"])
@shared
def test_drive_tone_is_at_5_hz_with_harmonics(records, drive, channel):
    record = records[drive]
    psd = welch_psd(record.data[channel], record.fs_hz, nperseg=len(record.data))
    peaks = peak_frequencies(psd, n=8, fmax=60.0)
    assert peaks[0].freq_hz == pytest.approx(5.00, abs=0.02)
    found = [p.freq_hz for p in peaks]
    for harmonic in (10.0, 15.0, 20.0):
        assert min(abs(f - harmonic) for f in found) < 0.05, f"no line near {harmonic} Hz in {found}"


@shared
def test_header_delta_x_moves_the_tone_to_5_17_hz(header_rate_records):
    tone, _ = _line(header_rate_records[1.0], "accelerometer_base", fmin=1.0, fmax=8.0)
    assert tone.freq_hz == pytest.approx(5.17, abs=0.02)


@shared
def test_mains_line_in_the_drive_off_noise_floor(records, header_rate_records):
    # the strongest line between 40 and 80 Hz on the base accelerometer with the drive off
    on_header_clock, _ = _line(header_rate_records[0.0], "accelerometer_base", fmin=40.0, fmax=80.0)
    on_time_column, psd = _line(records[0.0], "accelerometer_base", fmin=40.0, fmax=80.0)
    assert on_header_clock.freq_hz == pytest.approx(60.0, abs=0.05)
    assert on_time_column.freq_hz == pytest.approx(60.0 * 0.000586 / 0.000605, abs=0.05)  # 58.12 Hz
    assert on_time_column.prominence_db > 20.0
    # and it is a real line: it stands far above the floor around it
    floor = np.median(psd.psd[(psd.freq_hz > 40) & (psd.freq_hz < 80)])
    assert on_time_column.psd > 100 * floor


@shared
def test_board_line_near_600_hz_on_the_header_clock(records, header_rate_records):
    line, _ = _line(header_rate_records[0.0], "accelerometer_board", fmin=300.0, fmax=800.0)
    assert line.freq_hz == pytest.approx(600.0, abs=0.2)
    line, _ = _line(records[0.0], "accelerometer_board", fmin=300.0, fmax=800.0)
    assert line.freq_hz == pytest.approx(581.2, abs=0.2)


@shared
def test_grms_rises_with_drive_amplitude(records):
    level = {}
    for drive in DRIVES_V:
        psd = welch_psd(records[drive].data["accelerometer_base"], records[drive].fs_hz, unit="file unit")
        level[drive] = grms(psd)
    assert level[0.0] < level[0.5] < level[1.0]
    assert level[1.0] / level[0.5] == pytest.approx(2.0, rel=0.05)  # the shaker is linear here
    assert level[0.0] < 0.01 * level[0.5]


# ---------------------------------------------------------------- segmentation on real data


def _spliced(records, drive):
    """drive-off + drive + drive-off on one continuous time axis (the true edges are known)."""
    off = records[0.0].data["accelerometer_base"].to_numpy()
    on = records[drive].data["accelerometer_base"].to_numpy()
    accel = np.concatenate([off, on, off])
    time_s = np.arange(accel.size) / records[0.0].fs_hz
    return accel, time_s, time_s[off.size], time_s[off.size + on.size - 1]


SHORT_RECORD = {"window_s": 0.4, "min_duration_s": 2.0, "merge_gap_s": 0.5, "guard_s": 0.5, "min_quiet_s": 1.0}


@pytest.mark.parametrize("drive", [0.5, 1.0])
@shared
def test_segmentation_finds_exactly_the_drive(records, drive):
    accel, time_s, start, end = _spliced(records, drive)
    found = find_segments(accel, time_s, levels=[f"{drive} V drive"], **SHORT_RECORD)
    (run,) = found.excitation
    assert run.label == f"{drive} V drive"
    # within two samples of the splice: a 0.35 file-unit tone against a 0.001 floor
    assert abs(run.start_s - start) < 2.0 / records[0.0].fs_hz
    assert abs(run.end_s - end) < 2.0 / records[0.0].fs_hz
    assert len(found.quiescent) == 2
    assert found.quiescent[0].end_s < start - 0.5 + 1e-3 and found.quiescent[1].start_s > end + 0.5 - 1e-3
    # the energy measure separates the two states by orders of magnitude: the
    # drive sits > 100× above the threshold, the drive-off floor (mains hum,
    # sensor noise) stays within ~20 % of its median, under the threshold
    inside = (time_s > start + 0.5) & (time_s < end - 0.5)
    assert found.running_rms[inside].min() > 100 * found.threshold
    assert np.percentile(found.running_rms[time_s < start - 0.5], 99) < found.threshold


@shared
def test_drive_off_alone_has_no_run(records):
    record = records[0.0]
    found = find_segments(record.data["accelerometer_base"], record.time_s, **SHORT_RECORD)
    assert found.excitation == ()
    with pytest.raises(ImucharError, match="found 0 excitation runs"):
        find_segments(record.data["accelerometer_base"], record.time_s, levels=["0.5 V"], **SHORT_RECORD)


# ---------------------------------------------------------------- the reader on small synthetic files
# (these do not need the shared data)


def _lvm_text(rows, *, names=("time", "a", "b"), delta_x=("1.0", "0.01", "0.01"), samples=None, sep=",",
              x_columns="No", decimal=".", extra_header=""):
    samples = samples or [str(len(rows))] * len(names)
    header = [
        "LabVIEW Measurement", "Writer_Version" + sep + "2", "Separator" + sep + ("Comma" if sep == "," else "Tab"),
        "Decimal_Separator" + sep + decimal, "X_Columns" + sep + x_columns, "***End_of_Header***" + sep, "",
        "Channels" + sep + str(len(names)), "Samples" + sep + sep.join(samples),
        "X0" + sep + sep.join(["0"] * len(names)), "Delta_X" + sep + sep.join(delta_x),
        "***End_of_Header***" + sep, "X_Value" + sep + sep.join(names) + sep + "Comment",
    ]
    body = [sep + sep.join(row) for row in rows]
    return "\n".join(header + body + ([extra_header] if extra_header else [])) + "\n"


def _write(tmp_path, text, name="synthetic.lvm"):
    path = tmp_path / name
    path.write_text(text)
    return path


def _rows(n, with_time=True, decimal="."):
    rows = []
    for k in range(n):
        cells = ([f"{k * 0.01:.6f}"] if with_time else []) + [f"{np.sin(k / 5):.6f}", f"{k:.1f}"]
        rows.append([c.replace(".", decimal) for c in cells])
    return rows


def test_synthetic_time_column_and_ragged_tail(tmp_path):
    rows = _rows(50) + [["0.500000", "", ""], ["", "1.0", ""]]
    record = read_lvm(_write(tmp_path, _lvm_text(rows)))
    assert record.fs_source == "time column step" and record.fs_hz == pytest.approx(100.0)
    assert list(record.data.columns) == ["a", "b"] and len(record.data) == 50
    np.testing.assert_allclose(record.data["b"], np.arange(50.0))


def test_synthetic_header_rate_without_time_column(tmp_path):
    text = _lvm_text(_rows(40, with_time=False), names=("a", "b"), delta_x=("0,002", "0,002"), sep="\t",
                     decimal=",")
    record = read_lvm(_write(tmp_path, text.replace("\t0.", "\t0,")))
    assert record.fs_source == "header Delta_X" and record.fs_hz == pytest.approx(500.0)
    np.testing.assert_allclose(np.diff(record.time_s), 0.002)
    assert record.time_column_step_s is None


@pytest.mark.parametrize(
    "text, message",
    [
        (lambda: "not an lvm\n", "line 1: not a LabVIEW measurement file"),
        (lambda: _lvm_text(_rows(30, with_time=False), names=("a", "b"), delta_x=("0.01", "0.02")), "pass fs_hz"),
        (lambda: _lvm_text(_rows(10) + [["", "", ""]] + _rows(5)), "line 24: empty cells in the middle"),
        (lambda: _lvm_text(_rows(10), x_columns="One"), "X_Columns is 'One'"),
        (lambda: _lvm_text(_rows(10), extra_header="***End_of_Header***,"), "second data segment"),
        (lambda: _lvm_text(_rows(10), names=("time", "a", "a")), "channel names repeat"),
    ],
)
def test_synthetic_bad_files_name_the_file_and_line(tmp_path, text, message):
    with pytest.raises(ImucharError, match=message) as info:
        read_lvm(_write(tmp_path, text()))
    assert "synthetic.lvm" in str(info.value)


def test_missing_file_and_bad_rate(tmp_path):
    with pytest.raises(ImucharError, match="file not found"):
        read_lvm(tmp_path / "absent.lvm")
    path = _write(tmp_path, _lvm_text(_rows(10)))
    with pytest.raises(ImucharError, match=r"fs_hz \[Hz\] must be a positive finite number, got -3"):
        read_lvm(path, fs_hz=-3)
