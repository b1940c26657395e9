"""The streamed flicker generator: Kasdin's output within its stated error, the same however it is taken."""

from __future__ import annotations

import numpy as np
import pytest

from imuchar_helpers.analysis.allan import allan_deviation
from imuchar_helpers.analysis.noise import FlickerStream, flicker_noise, flicker_noise_streamed
from imuchar_helpers.errors import ImucharError

FLOOR = 0.6643  # IEEE 952: σ = √(2 ln 2/π)·B


@pytest.mark.slow
def test_stream_is_kasdins_flicker_within_the_stated_error():
    """Same seeds (the same white noise): the docstring's numbers with a margin for fewer, shorter records."""
    n, fs = 1 << 20, 100.0
    ratios, stream_adev, kasdin_adev = [], [], []
    for seed in range(4):
        exact = flicker_noise(n, fs, 1.0, rng=np.random.default_rng(seed))
        streamed = flicker_noise_streamed(n, fs, 1.0, rng=np.random.default_rng(seed))
        assert np.std(exact - streamed) < 0.04 * np.std(exact)  # measured 2.6–3.2 %
        a, b = allan_deviation(exact, fs), allan_deviation(streamed, fs)
        ratios.append(b.adev / a.adev)
        kasdin_adev.append(a.adev)
        stream_adev.append(b.adev)
    m = a.m
    upto = m <= n // 8
    mean_ratio = np.mean(ratios, axis=0)[upto]
    assert mean_ratio.min() > 0.98 and mean_ratio.max() < 1.02  # measured 0.989–1.003
    floor = np.mean(stream_adev, axis=0) / FLOOR
    kasdin = np.mean(kasdin_adev, axis=0) / FLOOR
    middle = (m >= 4) & (m <= n // 128)  # where 4 records scatter by a few per cent
    assert np.all(np.abs(floor[middle] - 1) < 0.05)
    assert np.all(np.abs(floor[middle] - kasdin[middle]) < 0.02)


def test_stream_is_the_same_however_it_is_taken():
    n = 300_000
    whole = FlickerStream(50.0, 2e-3, n, rng=np.random.default_rng(7), block=1 << 16).take(n)
    stream = FlickerStream(50.0, 2e-3, n, rng=np.random.default_rng(7), block=1 << 16)
    pieces = [stream.take(k) for k in (1, 999, 65_536, 100_000, n - 166_536)]
    np.testing.assert_array_equal(np.concatenate(pieces), whole)


def test_stream_memory_does_not_grow_with_the_record():
    """The filters and histories are sized by the grids, not the record: a day at 1 kHz holds a few MB."""
    day = FlickerStream(1000.0, 1e-3, 86_400_000, rng=np.random.default_rng(0))
    held = day._fir0.taps.size + day._fir0.history.size + sum(f.taps.size + f.history.size for f in day._levels)
    assert held * 8 < 2 << 20
    assert day.take(10).shape == (10,)


def test_stream_rejects_bad_arguments():
    with pytest.raises(ImucharError, match="bias_instability"):
        FlickerStream(10.0, -1.0, 100, rng=np.random.default_rng(0))
    with pytest.raises(ImucharError, match="power of two"):
        FlickerStream(10.0, 1.0, 100, rng=np.random.default_rng(0), block=1000)
    assert flicker_noise_streamed(0, 10.0, 1.0, rng=np.random.default_rng(0)).size == 0


# --------------------------------------------------------------------------- the gyro model's streamed path

from imuchar_helpers.analysis.gyro_model import GyroModel, GyroParams  # noqa: E402

PARAMS = GyroParams(arw_deg_rt_hr=0.2, bias_instability_deg_hr=3.0, rrw_deg_hr_rt_hr=1.0, range_deg_s=150.0,
                    constant_bias_deg_s=(0.01, -0.02, 0.0), g_sensitivity_deg_s_per_m_s2=1e-3)


def test_long_record_path_is_taken_above_the_threshold(tmp_path):
    model = GyroModel(PARAMS)
    small = model.simulate_static(600.0, 100.0, seed=3, keep_components=False, stream_above=60_000,
                                  scratch_dir=tmp_path)
    assert not isinstance(small.rate_deg_s, np.memmap)
    long = model.simulate_static(600.0, 100.0, seed=3, keep_components=False, stream_above=59_999, scratch_dir=tmp_path)
    assert isinstance(long.rate_deg_s, np.memmap) and isinstance(long.time_s, np.memmap)
    assert not long.rate_deg_s.flags.writeable
    assert list(tmp_path.iterdir()) == []  # the scratch files are unlinked at once
    np.testing.assert_array_equal(long.time_s, small.time_s)
    # with components kept the whole-array path is used whatever the length
    kept = model.simulate_static(600.0, 100.0, seed=3, keep_components=True, stream_above=10)
    assert "flicker" in kept.components_deg_s


def test_streamed_record_without_flicker_is_the_whole_array_record_bit_for_bit():
    quiet = PARAMS.switched_off("flicker")
    model = GyroModel(quiet)
    whole = model.simulate_static(600.0, 100.0, seed=5, keep_components=False, accel=(0.0, 0.0, 9.80665))
    streamed = model.simulate_static(600.0, 100.0, seed=5, keep_components=False, accel=(0.0, 0.0, 9.80665),
                                     stream_above=100, block_rows=7_777)
    np.testing.assert_array_equal(streamed.rate_deg_s, whole.rate_deg_s)
    one_axis = model.simulate_static(600.0, 100.0, seed=5, keep_components=False, accel=(0.0, 0.0, 9.80665),
                                     stream_above=100, axes=("z",))
    assert one_axis.axes == ("z",) and one_axis.rate_deg_s.shape == (60_000, 1)
    np.testing.assert_array_equal(one_axis.rate_deg_s[:, 0], whole.rate_deg_s[:, 2])


@pytest.mark.slow
def test_streamed_record_does_not_depend_on_the_block_size():
    model = GyroModel(PARAMS)
    a = model.simulate_static(3600.0, 50.0, seed=9, keep_components=False, stream_above=100, block_rows=1_000)
    b = model.simulate_static(3600.0, 50.0, seed=9, keep_components=False, stream_above=100, block_rows=65_537)
    np.testing.assert_array_equal(a.rate_deg_s, b.rate_deg_s)
    flicker_only = GyroModel(GyroParams(bias_instability_deg_hr=3.0)).simulate_static(
        3600.0, 50.0, seed=9, keep_components=False, stream_above=100)
    np.testing.assert_allclose(flicker_only.rate_deg_s.mean(axis=0), 0.0, atol=1e-15)  # the record mean is removed


def test_streamed_simulation_recovers_its_terms():
    """ADEV of a streamed record against the IEEE 952 lines of its terms (white at 1 s, the flicker floor)."""
    params = GyroParams(arw_deg_rt_hr=0.05, bias_instability_deg_hr=2.0)
    sim = GyroModel(params).simulate_static(2 * 3600.0, 100.0, seed=1, keep_components=False, stream_above=100,
                                            axes=("x",))
    adev = allan_deviation(sim.rate_deg_s[:, 0], 100.0, confidence=0.95, noise_model="auto")
    n_density, b = 0.05 / 60, 2.0 / 3600
    theory = np.sqrt(n_density**2 / adev.tau_s + (FLOOR * b) ** 2)
    near = (adev.tau_s >= 0.1) & (adev.tau_s <= 300)
    assert np.all((adev.lower[near] <= theory[near]) & (theory[near] <= adev.upper[near]))
    np.testing.assert_allclose(adev.adev[adev.tau_s <= 10], theory[adev.tau_s <= 10], rtol=0.03)


def test_allan_deviation_of_a_mapped_record_makes_no_full_length_copy(tmp_path, monkeypatch):
    """What chapter 05 does with a streamed record: the ADEV reads the mapped file, its phase goes to a scratch file."""
    import tracemalloc

    from imuchar_helpers.analysis.allan import kernels

    n = 1 << 21
    mapped = np.lib.format.open_memmap(tmp_path / "rate.npy", mode="w+", dtype=np.float64, shape=(n, 3))
    for start in range(0, n, 1 << 18):
        mapped[start:start + (1 << 18)] = np.random.default_rng(start).standard_normal((1 << 18, 3))
    mapped.flags.writeable = False
    monkeypatch.setattr(kernels, "PHASE_IN_MEMORY_BYTES", 1 << 20)
    allan_deviation(mapped[:10_000], 100.0, noise_model="auto", confidence=0.95)  # compile and import first
    tracemalloc.start()
    try:
        result = allan_deviation(mapped, 100.0, noise_model="auto", confidence=0.95)
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    assert peak < n * 8 / 4  # well under one full-length float64 channel (16 MiB)
    assert result.adev.shape[1] == 3 and abs(result.adev[0, 0] - 1.0) < 0.01
