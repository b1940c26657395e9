"""The read-once cache proves its bytes: a damaged entry is never used, never sticks; no partial entry, no leftovers."""

from __future__ import annotations

import errno
import os
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pytest

from imuchar_helpers.errors import ImucharError
from imuchar_helpers.io import cache, cache_store
from imuchar_helpers.io.cache import cached_run, tree_sha256
from imuchar_helpers.io.cache.arrays import npy_header
from imuchar_helpers.io.cache_store import CacheCorrupt, Limits
from imuchar_helpers.io.layout import load_layout
from imuchar_helpers.io.reading import read_run

from conftest import SIMPLE_LAYOUT


@pytest.fixture
def run(tmp_path):
    from conftest import write_simple_csv

    csv = tmp_path / "run.csv"
    write_simple_csv(csv, n=3000)
    (tmp_path / "simple.toml").write_text(textwrap.dedent(SIMPLE_LAYOUT))
    return csv, load_layout(tmp_path / "simple.toml"), tmp_path / "cache"


def _entry(root: Path) -> Path:
    (entry,) = [p for p in root.iterdir() if p.is_dir() and not p.name.startswith(".") and p.name != "inputs"]
    return entry


def _said(capsys) -> list[str]:
    return [line for line in capsys.readouterr().err.splitlines() if line.startswith("warning: the cache")]


def test_values_overwritten_in_place_are_detected_and_the_numbers_come_from_the_source(run, capsys):
    csv, layout, root = run
    truth = read_run(csv, layout)
    cached_run(csv, layout, root=root)
    channels = _entry(root) / "channels.npy"
    size = channels.stat().st_size
    with open(channels, "r+b") as handle:  # ten values, same size: a gyro bias of 16.55 deg/s
        handle.seek(size - 10 * 8)
        handle.write(np.full(10, 16.55).tobytes())
    assert channels.stat().st_size == size
    again = cached_run(csv, layout, root=root)
    np.testing.assert_array_equal(again.channels.to_numpy(), truth.channels.to_numpy())
    lines = _said(capsys)
    assert len(lines) == 1 and "channels.npy: its bytes changed" in lines[0] and "converted again" in lines[0]
    cached_run(csv, layout, root=root)
    assert _said(capsys) == [], "the rebuilt entry passes its check: one warning, not one per load"


@pytest.mark.parametrize("name, keep", [("channels.npy", 0.5), ("time.npy", 0.0), ("channels.npy", 0.999)])
def test_a_file_cut_short_is_rebuilt_never_a_sticky_mmap_error(run, capsys, name, keep):
    csv, layout, root = run
    cached_run(csv, layout, root=root)
    path = _entry(root) / name
    os.truncate(path, int(path.stat().st_size * keep))
    for _ in range(2):  # and every later build reads it without a word
        data = cached_run(csv, layout, root=root)
        np.testing.assert_array_equal(data.channels.to_numpy(), read_run(csv, layout).channels.to_numpy())
    lines = _said(capsys)
    assert len(lines) == 1 and "cut short" in lines[0] and "mmap" not in lines[0]


def test_a_missing_or_damaged_meta_and_an_old_entry_are_rebuilt(run):
    csv, layout, root = run
    cached_run(csv, layout, root=root)
    entry = _entry(root)
    meta = (entry / "meta.json").read_text()
    (entry / "meta.json").write_text(meta.replace('"files"', '"no_files"'))  # as written by cache version 1
    with pytest.raises(CacheCorrupt, match="lists no checksums"):
        cache.load(entry, source=csv)
    cached_run(csv, layout, root=root)
    cache.load(_entry(root), source=csv)  # checked, passes
    (_entry(root) / "meta.json").write_text("{")
    np.testing.assert_array_equal(cached_run(csv, layout, root=root).time_s, read_run(csv, layout).time_s)


def test_an_entry_that_fails_again_after_rebuilding_is_one_line(run, monkeypatch):
    csv, layout, root = run
    cached_run(csv, layout, root=root)

    def always_bad(folder, meta):
        raise CacheCorrupt("time.npy: its bytes changed since it was written")

    monkeypatch.setattr(cache_store, "verify", always_bad)
    with pytest.raises(ImucharError, match="fails its check again right after it was written.*disk may be failing"):
        cached_run(csv, layout, root=root)


def test_a_full_disk_leaves_no_partial_entry_and_says_so(run, monkeypatch):
    csv, layout, root = run
    real_save = np.save

    def full(path, *args, **kwargs):
        if str(path).endswith("time.npy"):
            real_save(path, *args, **kwargs)
            raise OSError(errno.ENOSPC, "No space left on device")
        return real_save(path, *args, **kwargs)

    monkeypatch.setattr(np, "save", full)
    with pytest.raises(ImucharError, match="disk holding the read-once cache is full.*Free some space"):
        cached_run(csv, layout, root=root)
    left = [p.name for p in root.iterdir() if p.name != "inputs" and not p.name.endswith(".lock")]
    assert left == [], f"no partial entry or temporary folder: {left}"
    monkeypatch.setattr(np, "save", real_save)
    cached_run(csv, layout, root=root)  # the next build, with space, converts it


def test_arrays_are_written_with_write_not_through_a_memory_map(run, monkeypatch):
    csv, layout, root = run

    real = np.lib.format.open_memmap

    def no_writing_map(*args, mode="r+", **kwargs):
        if mode != "r":
            raise AssertionError("the cache must not write through a memory map (a full disk would be a SIGBUS)")
        return real(*args, mode=mode, **kwargs)

    monkeypatch.setattr(np.lib.format, "open_memmap", no_writing_map)
    cached_run(csv, layout, root=root)


def test_temporary_folders_of_dead_writers_are_removed_and_live_ones_kept(tmp_path):
    root = tmp_path / "cache"
    root.mkdir()
    dead = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"], capture_output=True, text=True)
    key = "0123456789abcdef0123456789abcdef"
    gone = root / f".{key}.{int(dead.stdout)}.abc123"
    alive = root / f".{key}.{os.getppid()}.def456"
    old = root / f".{key}.xyz789"  # written before the folder names carried the pid
    for folder in (gone, alive, old):
        folder.mkdir()
        (folder / "time.npy").write_bytes(b"partial")
    os.utime(old, (time.time() - 7200, time.time() - 7200))
    removed = cache_store.clean_temporaries(root)
    assert sorted(removed) == sorted([gone, old]) and alive.is_dir()


def _fake_entry(root: Path, name: str, size: int, used: float) -> Path:
    folder = root / name
    folder.mkdir(parents=True)
    (folder / "channels.npy").write_bytes(b"\0" * size)
    (folder / cache_store.USED).touch()
    os.utime(folder / cache_store.USED, (used, used))
    return folder


def test_entries_are_evicted_by_age_then_by_size_least_recently_used_first(tmp_path):
    root, now = tmp_path / "cache", time.time()
    day = 86400.0
    ancient = _fake_entry(root, "a" * 32, 1000, now - 40 * day)
    older = _fake_entry(root, "b" * 32, 4000, now - 5 * day)
    newer = _fake_entry(root, "c" * 32, 4000, now - 2 * day)
    recent = _fake_entry(root, "d" * 32, 4000, now - 60)
    removed = cache_store.evict(root, Limits(max_gb=9000 / 1e9, max_days=30), now=now)
    assert removed == [ancient, older]
    assert newer.is_dir() and recent.is_dir()
    assert cache_store.evict(root, Limits(max_gb=0, max_days=30), now=now) == [newer]
    assert recent.is_dir(), "an entry used in the last hour is kept (a build running now may need it)"


def test_the_limits_come_from_the_make_variables_and_are_checked(monkeypatch):
    assert Limits.from_environment() == Limits(20.0, 30.0)
    monkeypatch.setenv("IMUCHAR_CACHE_MAX_GB", "5")
    monkeypatch.setenv("IMUCHAR_CACHE_MAX_DAYS", "0.5")
    assert Limits.from_environment() == Limits(5.0, 0.5)
    for bad in ("-1", "lots", "inf", "nan"):
        monkeypatch.setenv("IMUCHAR_CACHE_MAX_GB", bad)
        with pytest.raises(ImucharError, match="CACHE_MAX_GB=.* is not a number ≥ 0"):
            Limits.from_environment()


def test_a_bag_folder_is_digested_by_its_files_and_a_fifo_inside_never_blocks(tmp_path):
    from imuchar_helpers.pipeline.digests import Digests

    bag = tmp_path / "bag"
    bag.mkdir()
    (bag / "metadata.yaml").write_text("rosbag2_bagfile_information: {}\n")
    (bag / "bag_0.mcap").write_bytes(b"\x89MCAP0\r\n" + b"a" * 100)
    first = tree_sha256(bag)
    assert first == Digests(tmp_path / "d.json").of(bag), "the build and the cache give a folder the same digest"
    (bag / "bag_0.mcap").write_bytes(b"\x89MCAP0\r\n" + b"b" * 100)
    second = tree_sha256(bag)
    assert second != first and not second.startswith("not-a-file")
    assert Digests(tmp_path / "d.json").of(bag) == second
    os.mkfifo(bag / "pipe")
    started = time.monotonic()
    assert tree_sha256(bag) != second and time.monotonic() - started < 5


@pytest.mark.slow
def test_the_check_of_a_1e7_sample_record_costs_one_read_pass(tmp_path):
    """Measures the check on 10⁷ samples of six channels (560 MB of arrays); printed with -s."""
    folder = tmp_path / "entry"
    folder.mkdir()
    n = 10_000_000
    np.save(folder / "time.npy", np.arange(n, dtype=np.float64) * 1e-3)
    with open(folder / "channels.npy", "wb") as handle:
        handle.write(npy_header({"descr": "<f8", "fortran_order": False, "shape": (6, n)}))
        for i in range(6):
            handle.write(np.random.default_rng(i).standard_normal(n).data)
    meta = {"files": cache_store.durable_files(folder)}
    started = time.perf_counter()
    cache_store.verify(folder, meta)
    seconds = time.perf_counter() - started
    print(f"\ncheck of {sum(f['size'] for f in meta['files'].values()) / 1e6:.0f} MB: {seconds:.2f} s")
    assert seconds < 30
    with open(folder / "channels.npy", "r+b") as handle:
        handle.seek(3 * 8 * n)
        handle.write(np.float64(1.0).tobytes())
    with pytest.raises(CacheCorrupt):
        cache_store.verify(folder, meta)
