"""The read-once cache: identical data to a fresh read, atomic, shared, converted in chunks when large."""

from __future__ import annotations

import gzip
import multiprocessing
import textwrap
import warnings
from pathlib import Path

import numpy as np
import pytest

from imuchar_helpers.errors import ImucharError, ImucharWarning
from imuchar_helpers.io import cache
from imuchar_helpers.io.cache import cached_run, conversion, default_root
from imuchar_helpers.io.cache import chunked as streamed
from imuchar_helpers.io.layout import load_layout
from imuchar_helpers.io.reading import read_run

from conftest import SIMPLE_LAYOUT

ROOT = Path(__file__).resolve().parents[2]
LAYOUT = textwrap.dedent(SIMPLE_LAYOUT)


def _write_csv(path: Path, n: int, *, seed: int = 0, repeat_at: int | None = None, gz: bool = False) -> Path:
    rng = np.random.default_rng(seed)
    t = 1000.0 + np.cumsum(rng.uniform(0.5, 1.5, n))
    if repeat_at is not None:
        t[repeat_at] = t[repeat_at - 1]
    data = np.column_stack([t, 1e-3 * rng.standard_normal((n, 3)), [0, 0, 1] + 1e-3 * rng.standard_normal((n, 3))])
    text = "t_ms,gx,gy,gz,ax,ay,az\n" + "\n".join(",".join(f"{v:.17g}" for v in row) for row in data) + "\n"
    if gz:
        path.write_bytes(gzip.compress(text.encode()))
    else:
        path.write_text(text)
    return path


def _same(a, b) -> None:
    np.testing.assert_array_equal(np.asarray(a.time_s), np.asarray(b.time_s))
    np.testing.assert_array_equal(a.channels.to_numpy(), b.channels.to_numpy())
    assert list(a.channels.columns) == list(b.channels.columns)
    assert a.sample_rate_hz == b.sample_rate_hz and a.rate_source == b.rate_source and a.warnings == b.warnings


def _warned(function):
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", ImucharWarning)
        value = function()
    return value, [str(w.message) for w in caught if issubclass(w.category, ImucharWarning)]


@pytest.fixture
def layout(tmp_path):
    path = tmp_path / "simple.toml"
    path.write_text(LAYOUT)
    return load_layout(path)


def test_cache_gives_the_csv_read_exactly_and_maps_it(tmp_path, layout):
    csv = _write_csv(tmp_path / "run.csv", 5000, repeat_at=700)
    fresh, fresh_warnings = _warned(lambda: read_run(csv, layout))
    first, first_warnings = _warned(lambda: cached_run(csv, layout, root=tmp_path / "cache"))
    again, again_warnings = _warned(lambda: cached_run(csv, layout, root=tmp_path / "cache"))
    for data in (first, again):
        _same(fresh, data)
    assert fresh_warnings == first_warnings == again_warnings and "repeated timestamp" in fresh_warnings[0]
    # memory-mapped, read-only, and values() is a view of the map (no copy into anonymous memory)
    block = again.channels.to_numpy()
    assert not block.flags.writeable
    assert np.shares_memory(again.values("imu", "gyro"), block)
    assert len([p for p in (tmp_path / "cache").iterdir() if p.is_dir() and len(p.name) == 32]) == 1


def test_a_changed_input_or_layout_gets_a_new_cache(tmp_path, layout):
    csv = _write_csv(tmp_path / "run.csv", 300)
    root = tmp_path / "cache"
    before = cached_run(csv, layout, root=root)
    _write_csv(csv, 300, seed=1)
    after = cached_run(csv, layout, root=root)
    assert not np.array_equal(before.channels.to_numpy(), after.channels.to_numpy())
    _same(read_run(csv, layout), after)
    layout.path.write_text(LAYOUT.replace('unit = "rad/s"', 'unit = "deg/s"'))
    degrees = cached_run(csv, load_layout(layout.path), root=root)
    np.testing.assert_allclose(degrees.values("imu", "gyro"), np.radians(after.values("imu", "gyro")), rtol=1e-15)


@pytest.mark.slow
def test_chunked_conversion_equals_the_whole_file_read(tmp_path, layout, monkeypatch):
    csv = _write_csv(tmp_path / "run.csv", 20_000, repeat_at=12_345)
    gz = _write_csv(tmp_path / "run.csv.gz", 20_000, repeat_at=12_345, gz=True)
    monkeypatch.setattr(conversion, "IN_MEMORY_LIMIT_BYTES", 1000)
    monkeypatch.setattr(streamed, "CHUNK_BYTES", 50_000)  # many chunks, row boundaries inside them
    for path in (csv, gz):
        fresh, fresh_warnings = _warned(lambda: read_run(path, layout))
        chunked, chunked_warnings = _warned(lambda: cached_run(path, layout, root=tmp_path / "cache"))
        _same(fresh, chunked)
        assert chunked_warnings == fresh_warnings


def test_chunked_conversion_reports_bad_input_like_the_reader(tmp_path, layout, monkeypatch):
    monkeypatch.setattr(conversion, "IN_MEMORY_LIMIT_BYTES", 100)
    monkeypatch.setattr(streamed, "CHUNK_BYTES", 20_000)
    csv = _write_csv(tmp_path / "run.csv", 3000)
    lines = csv.read_text().splitlines()
    fields = lines[2500].split(",")
    fields[0] = str(float(fields[0]) - 1e6)
    lines[2500] = ",".join(fields)
    csv.write_text("\n".join(lines) + "\n")
    with pytest.raises(ImucharError) as fresh:
        read_run(csv, layout)
    with pytest.raises(ImucharError) as chunked:
        cached_run(csv, layout, root=tmp_path / "cache")
    assert str(chunked.value) == str(fresh.value) and "line 2501" in str(fresh.value)
    lines[1200] = lines[1200].replace(",", ",abc", 1)
    csv.write_text("\n".join(lines) + "\n")
    with pytest.raises(ImucharError, match="line 1201.*not a number"):
        cached_run(csv, layout, root=tmp_path / "cache")
    assert not [p for p in (tmp_path / "cache").iterdir() if p.is_dir() and p.name != "inputs"]


def _convert_in_child(args):
    csv, layout_path, root = args
    data = cached_run(Path(csv), load_layout(Path(layout_path)), root=Path(root))
    return float(np.asarray(data.channels.to_numpy()).sum())


@pytest.mark.slow
def test_concurrent_conversions_share_one_complete_cache(tmp_path, layout):
    csv = _write_csv(tmp_path / "run.csv", 50_000)
    root = tmp_path / "cache"
    with multiprocessing.get_context("fork").Pool(2) as pool:
        sums = pool.map(_convert_in_child, [(str(csv), str(layout.path), str(root))] * 4)
    assert len(set(sums)) == 1
    folders = [p for p in root.iterdir() if p.is_dir() and p.name != "inputs"]
    assert len(folders) == 1 and not folders[0].name.startswith(".")


def test_default_root_is_beside_the_runs(tmp_path, monkeypatch):
    monkeypatch.delenv(cache.CACHE_ENV, raising=False)
    assert (default_root(tmp_path / "reports" / "run-a" / ".staging" / "01_static_bias")
            == (tmp_path / "reports" / ".cache").resolve())
    assert default_root(tmp_path / "reports" / "run-a") == (tmp_path / "reports" / ".cache").resolve()
    monkeypatch.setenv(cache.CACHE_ENV, str(tmp_path / "elsewhere"))
    assert default_root(tmp_path / "reports" / "run-a") == tmp_path / "elsewhere"


def test_the_real_phone_record_reads_the_same_through_the_cache(tmp_path):
    layout = load_layout(ROOT / "data/layouts/samsung_s5.toml")
    csv = ROOT / "data/real/samsung_galaxy_s5_static_10Hz.csv.gz"
    _same(read_run(csv, layout), cached_run(csv, layout, root=tmp_path / "cache"))


@pytest.mark.parametrize("final_newline", [True, False])
@pytest.mark.slow
def test_chunked_conversion_drops_a_truncated_last_line_as_the_reader_does(tmp_path, layout, monkeypatch,
                                                                           final_newline):
    monkeypatch.setattr(conversion, "IN_MEMORY_LIMIT_BYTES", 100)
    monkeypatch.setattr(streamed, "CHUNK_BYTES", 20_000)
    for gz in (False, True):
        csv = _write_csv(tmp_path / f"cut{final_newline}.csv", 3000)
        text = csv.read_text().rstrip("\n") + "\n" + "1e9,0.1,0.2" + ("\n" if final_newline else "")
        if gz:
            csv = tmp_path / f"cut{final_newline}.csv.gz"
            csv.write_bytes(gzip.compress(text.encode()))
        else:
            csv.write_text(text)
        fresh, fresh_warnings = _warned(lambda: read_run(csv, layout))
        chunked, chunked_warnings = _warned(lambda: cached_run(csv, layout, root=tmp_path / "cache"))
        _same(fresh, chunked)
        assert chunked_warnings == fresh_warnings and "truncated last line dropped" in fresh_warnings[0]
