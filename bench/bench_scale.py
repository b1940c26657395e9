"""Benchmark: the build's time and peak memory against record length, with scaling exponents.

For each length it writes a synthetic six-channel static record (one IMU,
gyro in deg/s with white noise, a bias drift and a random walk, accelerometer
with gravity on z) as a CSV, builds the chosen chapters with the real build
(``python -m imuchar_helpers.pipeline report``, what ``make report`` runs), and samples every 0.2 s the ``RssAnon`` of
every
process of the build's process tree (launchers, kernels, nbconvert) from
``/proc/<pid>/status``. Pages of the memory-mapped cache are file-backed
(``RssFile``) and do not count, as the issue's budget says.

It prints, per length: rows, CSV size, wall time, the peak of the summed
RssAnon and the largest single process, and the exponent k of
``time ∝ N^k`` and ``memory ∝ N^k`` between the lengths measured. It exits 1
if a budget given with ``--budget-gb`` is exceeded.

The chapters default to 01, 02 and 05. Chapter 05 (the gyro model) simulates
each gyro twice at the run's own length and rate (datasheet and measured sets)
plus the x axis once per term for its term-by-term figure; above 2²² samples
(70 min at 1 kHz) those records are simulated block by block into memory-mapped
scratch files (``analysis/gyro_model.py``, "Long records"), so its memory stays
flat while its time grows with the record.

Usage::

    python bench/bench_scale.py --hours 1 3 6 --rate 1000 --chapters 01_static_bias 02_allan_variance
    python bench/bench_scale.py --hours 1 6 --rate 1000 --chapters 01_static_bias 02_allan_variance 05_gyro_model
    python bench/bench_scale.py --hours 24 --rate 1000 --budget-gb 4 \
        --chapters 01_static_bias 02_allan_variance 05_gyro_model   # the issue's 24 h goal

The record is written as a CSV (not timed: only the build is), which the first
chapter converts in chunks into the read-once cache, as a user's CSV would be.

The records are written to ``--work`` (default ``/tmp/imuchar-bench-scale``)
and removed afterwards unless ``--keep``.
"""

from __future__ import annotations

import argparse
import os
import shutil
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))
from helpers import imu_layout  # noqa: E402  (the tests' layout text, shared)

LAYOUT = imu_layout(name="bench6", description="synthetic six-channel static IMU for the scale benchmark",
                    time_column="t_s", time_unit="s", gyro_unit="deg/s", accel_unit="m/s^2")


def write_record(path: Path, hours: float, rate_hz: float, *, seed: int = 24) -> int:
    """A static record as CSV, written in chunks (never whole in memory); returns the row count."""
    import pyarrow as pa
    import pyarrow.csv as pacsv

    n = int(round(hours * 3600 * rate_hz))
    rng = np.random.default_rng(seed)
    chunk = 2_000_000
    walk = np.zeros(6)
    names = ["t_s", "gx", "gy", "gz", "ax", "ay", "az"]
    with pacsv.CSVWriter(str(path), pa.schema([(name, pa.float64()) for name in names])) as writer:
        for start in range(0, n, chunk):
            m = min(chunk, n - start)
            t = (start + np.arange(m)) / rate_hz
            white = rng.standard_normal((m, 6)) * [0.01, 0.01, 0.01, 0.002, 0.002, 0.002]
            steps = rng.standard_normal((m, 6)) * [1e-6, 1e-6, 1e-6, 2e-7, 2e-7, 2e-7]
            drift = walk + np.cumsum(steps, axis=0)
            walk = drift[-1]
            values = white + drift + [0.02, -0.01, 0.005, 0.01, -0.02, 9.80665]
            # Rounded like a logger writes them (7 significant digits), which keeps the CSV realistic in size.
            table = pa.table([pa.array(np.round(t, 6))] + [pa.array(np.round(values[:, i], 7)) for i in range(6)],
                             names=names)
            writer.write_table(table)
    return n


class TreeSampler(threading.Thread):
    """Samples the summed RssAnon of a process and all its descendants."""

    def __init__(self, pid: int, interval_s: float = 0.2):
        super().__init__(daemon=True)
        self.pid, self.interval_s = pid, interval_s
        self.peak_total_kb = 0
        self.peak_single = (0, "")
        self.peak_chapter: dict[str, int] = {}  # chapter -> peak RssAnon of its launcher and kernel together, kB
        self.stop = threading.Event()

    @staticmethod
    def _status(pid: int) -> dict:
        out = {}
        try:
            with open(f"/proc/{pid}/status") as handle:
                for line in handle:
                    key, _, value = line.partition(":")
                    if key in ("PPid", "RssAnon", "Name"):
                        out[key] = value.strip()
        except OSError:
            pass
        return out

    def _tree(self) -> list[tuple[int, int, str]]:
        parents, info = {}, {}
        for entry in os.listdir("/proc"):
            if entry.isdigit():
                status = self._status(int(entry))
                if "PPid" in status:
                    parents[int(entry)] = int(status["PPid"])
                    info[int(entry)] = status
        members, frontier = {self.pid}, [self.pid]
        children: dict[int, list[int]] = {}
        for child, parent in parents.items():
            children.setdefault(parent, []).append(child)
        while frontier:
            for child in children.get(frontier.pop(), []):
                if child not in members:
                    members.add(child)
                    frontier.append(child)
        rows = []
        names = {pid: self._cmdline(pid) or info.get(pid, {}).get("Name", "") for pid in members}
        for pid in members:
            anon = info.get(pid, {}).get("RssAnon", "0 kB").split()[0]
            rows.append((pid, int(anon), names[pid], self._chapter_of(pid, parents, names)))
        return rows

    @staticmethod
    def _chapter_of(pid: int, parents: dict, names: dict) -> str | None:
        """The chapter whose ``build chapter`` process is ``pid`` or an ancestor of it (its kernel), else None."""
        while pid in names:
            if names[pid].startswith("--chapter "):
                return names[pid].split()[1]
            pid = parents.get(pid, -1)
        return None

    @staticmethod
    def _cmdline(pid: int) -> str:
        try:
            parts = Path(f"/proc/{pid}/cmdline").read_bytes().split(b"\0")
        except OSError:
            return ""
        text = " ".join(p.decode(errors="replace") for p in parts if p)
        for marker in ("--chapter ", "ipykernel", "merge", "index", "plan"):
            if marker in text:
                return text[text.index(marker):][:60]
        return text[:60]

    def run(self):
        while not self.stop.is_set():
            rows = self._tree()
            total = sum(r[1] for r in rows)
            self.peak_total_kb = max(self.peak_total_kb, total)
            biggest = max(rows, key=lambda r: r[1], default=(0, 0, "", None))
            if biggest[1] > self.peak_single[0]:
                self.peak_single = (biggest[1], biggest[2])
            chapters: dict[str, int] = {}
            for row in rows:
                if row[3] is not None:
                    chapters[row[3]] = chapters.get(row[3], 0) + row[1]
            for chapter, kb in chapters.items():
                self.peak_chapter[chapter] = max(self.peak_chapter.get(chapter, 0), kb)
            self.stop.wait(self.interval_s)


def build(manifest: Path, out: Path, jobs: int, env: dict, root: Path = ROOT) -> tuple[float, TreeSampler, int, str]:
    py = sys.executable
    start = time.perf_counter()
    # What make report runs: the build's one command (lock, plan, the plan's make with -jN, index, summary).
    command = [py, "-m", "imuchar_helpers.pipeline", "report", "--runs", str(manifest), "--out", str(out)]
    out.mkdir(parents=True, exist_ok=True)
    env = dict(env, MAKEFLAGS=f"-j{jobs}")
    process = subprocess.Popen(command, cwd=root, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    sampler = TreeSampler(process.pid)
    sampler.start()
    log = process.communicate()[0]
    sampler.stop.set()
    sampler.join()
    return time.perf_counter() - start, sampler, process.returncode, log


def _exponent(x, y) -> float:
    return float(np.polyfit(np.log(x), np.log(y), 1)[0]) if len(x) >= 2 else float("nan")


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--hours", type=float, nargs="+", default=[0.25, 0.5, 1.0])
    parser.add_argument("--rate", type=float, default=1000.0, help="sampling rate, Hz (default 1000)")
    parser.add_argument("--chapters", nargs="+", default=["01_static_bias", "02_allan_variance", "05_gyro_model"])
    parser.add_argument("--jobs", type=int, default=1, help="make -j (default 1)")
    parser.add_argument("--work", type=Path, default=Path("/tmp/imuchar-bench-scale"))
    parser.add_argument("--budget-gb", type=float, default=None, help="fail if the peak summed RssAnon exceeds this")
    parser.add_argument("--keep", action="store_true", help="keep the records and reports")
    parser.add_argument("--root", type=Path, default=ROOT,
                        help="project checkout to build with (e.g. an unpacked older commit, for before/after)")
    args = parser.parse_args(argv)

    env = dict(os.environ, MPLBACKEND="Agg", PYDEVD_DISABLE_FILE_VALIDATION="1", JUPYTER_PLATFORM_DIRS="1")
    env.pop("IMUCHAR_CACHE", None)
    if args.root.resolve() != ROOT:
        env["PYTHONPATH"] = str(args.root.resolve())
    args.work.mkdir(parents=True, exist_ok=True)
    (args.work / "bench6.toml").write_text(LAYOUT)
    rows = []
    failed = False
    for hours in args.hours:
        tag = f"{hours:g}h_{args.rate:g}Hz"
        csv = args.work / f"static_{tag}.csv"
        t0 = time.perf_counter()
        n = write_record(csv, hours, args.rate)
        written_s = time.perf_counter() - t0
        manifest = args.work / f"runs_{tag}.toml"
        chapters = ", ".join(f'"{c}"' for c in args.chapters)
        manifest.write_text(f'[[runs]]\nid = "bench-{tag.replace(".", "p")}"\ntitle = "synthetic {hours:g} h at '
                            f'{args.rate:g} Hz"\ncsv = "{csv.name}"\nlayout = "bench6.toml"\nkind = '
                            '"static"\nsynthetic = true\n'
                            f"chapters = [{chapters}]\n")
        out = args.work / f"reports_{tag}"
        shutil.rmtree(out, ignore_errors=True)
        seconds, sampler, code, log = build(manifest, out, args.jobs, env, args.root)
        ok = code == 0 and "FAILED" not in log
        failed |= not ok
        rows.append((hours, n, csv.stat().st_size, written_s, seconds, sampler.peak_total_kb / 2**20,
                     sampler.peak_single[0] / 2**20, sampler.peak_single[1], ok,
                     {c: kb / 2**20 for c, kb in sorted(sampler.peak_chapter.items())}))
        print(f"  {tag}: {seconds:.1f} s, peak RssAnon {sampler.peak_total_kb / 2**20:.2f} GB"
              f"{'' if ok else '  BUILD FAILED'}", flush=True)
        if not ok:
            print("\n".join(line for line in log.splitlines() if "FAILED" in line or "error" in line.lower())[:2000])
        if not args.keep:
            csv.unlink(missing_ok=True)
            shutil.rmtree(out, ignore_errors=True)
    print(f"\nbuild of chapters {' '.join(args.chapters)} (make -j{args.jobs}), six channels at {args.rate:g} Hz")
    print(f"{'record':>7} {'rows':>12} {'CSV GB':>7} | {'build s':>8} {'peak RssAnon GB':>16} {'largest process':>16}  "
          "which")
    for hours, n, size, _, seconds, total, single, name, ok, _ in rows:
        print(f"{hours:>6g}h {n:>12,} {size / 1e9:>7.2f} | {seconds:>8.1f} {total:>16.2f} {single:>16.2f}  {name}"
              f"{'' if ok else '  (FAILED)'}")
    print("peak RssAnon per chapter (its launcher and kernel), GB:")
    for hours, *_, per_chapter in rows:
        print(f"{hours:>6g}h  " + "  ".join(f"{chapter} {gb:.2f}" for chapter, gb in per_chapter.items()))
    if len(rows) >= 2:
        n_rows = [r[1] for r in rows]
        print(f"scaling: time ∝ N^{_exponent(n_rows, [r[4] for r in rows]):.2f}, "
              f"peak memory ∝ N^{_exponent(n_rows, [r[5] for r in rows]):.2f}")
    if args.budget_gb is not None and any(r[5] > args.budget_gb for r in rows):
        print(f"FAIL: peak RssAnon above the {args.budget_gb:g} GB budget", file=sys.stderr)
        return 1
    return 1 if failed else 0


if __name__ == "__main__":
    raise SystemExit(main())
