"""Before ``make report`` starts: how long each run that is about to be built should take.

``python -m imuchar_helpers.pipeline.estimate --runs RUNS --out OUT`` prints one
line per run whose chapters are missing or older than its recording, from the
record's length alone (no parse):

* rows: the cached count when the run was read before (``OUT/.cache``), else
  the file's size over the mean length of its first lines (for a ``.gz``
  file, the uncompressed size from the gzip trailer, exact below 4 GiB);
* time: per chapter a fixed cost (imports, kernel start, rendering) plus a
  cost per sample and channel, the coefficients measured by
  ``bench/bench_scale.py`` on a 2-core machine (``COST_S``). They are a guide
  (± a factor of two on a machine shared with other work), not a promise.
"""

from __future__ import annotations

import argparse
import gzip
import json
import sys
from pathlib import Path

from imuchar_helpers.errors import ImucharError
from imuchar_helpers.io.layout import load_layout
from imuchar_helpers.io.manifest import Run, load_manifest

#: (fixed s, s per sample·channel) per chapter, from bench/bench_scale.py at 1 kHz, six channels.
COST_S = {
    "01_static_bias": (6.0, 1.0e-6),
    "02_allan_variance": (7.0, 2.5e-6),
    "03_sine_sweep": (8.0, 2.0e-6),
    "04_random_vibration": (8.0, 2.0e-6),
    "05_gyro_model": (15.0, 6.0e-6),
}
_DEFAULT_COST = (8.0, 3.0e-6)
_HEAD_BYTES = 1 << 18


def estimated_rows(path: Path, cache_root: Path | None = None) -> tuple[int, str]:
    """Rows of a recording and how they were found ("cached", "estimated from the size")."""
    if cache_root is not None and cache_root.is_dir():
        for meta in cache_root.glob("*/meta.json"):
            try:
                info = json.loads(meta.read_text())
            except (OSError, ValueError):
                continue
            if Path(info.get("source", "")) == path and meta.stat().st_mtime >= path.stat().st_mtime:
                return int(info["n_samples"]), "cached"
    if path.suffix == ".gz":
        with gzip.open(path, "rb") as handle:
            head = handle.read(_HEAD_BYTES)
        with path.open("rb") as handle:
            handle.seek(-4, 2)
            total = int.from_bytes(handle.read(4), "little")
    else:
        with path.open("rb") as handle:
            head = handle.read(_HEAD_BYTES)
        total = path.stat().st_size
    if not head:
        return 0, "empty"
    lines = max(head.count(b"\n"), 1)
    return max(int(total / (len(head) / lines)) - 1, 0), "estimated from the size"


def _channels(run: Run) -> int:
    layout = load_layout(run.layout)
    devices = run.devices if run.devices is not None else tuple(layout.devices)
    return sum(len(spec.columns) for d in devices if d in layout.devices for spec in layout.devices[d].values())


def _stale(run: Run, out_root: Path) -> bool:
    pages = [out_root / run.id / f"{chapter}.html" for chapter in run.chapters]
    return any(not p.is_file() or p.stat().st_mtime < run.csv.stat().st_mtime for p in pages)


def estimate(runs_path: Path, out_root: Path) -> list[str]:
    """One line per run about to be built: rows, channels, chapters and the expected time."""
    lines, total = [], 0.0
    for run in load_manifest(runs_path):
        if not run.csv.is_file() or not run.layout.is_file() or not _stale(run, out_root):
            continue
        try:
            rows, how = estimated_rows(run.csv, out_root / ".cache")
            channels = _channels(run)
        except Exception:  # noqa: BLE001  (an estimate is advice: whatever is wrong with the input, its chapter reports it)
            continue
        seconds = sum(COST_S.get(c, _DEFAULT_COST)[0] + COST_S.get(c, _DEFAULT_COST)[1] * rows * channels
                      for c in run.chapters)
        total += seconds
        lines.append(f"estimate {run.id}: {rows:,} rows ({how}) × {channels} channels, chapters "
                     f"{' '.join(c[:2] for c in run.chapters)}: about {_duration(seconds)}")
    if len(lines) > 1:
        lines.append(f"estimate all: about {_duration(total)} one after the other (the build shares it over its jobs)")
    return lines


def _duration(seconds: float) -> str:
    if seconds < 90:
        return f"{seconds:.0f} s"
    if seconds < 5400:
        return f"{seconds / 60:.0f} min"
    return f"{seconds / 3600:.1f} h"


def main(argv: list[str] | None = None) -> int:
    """``python -m imuchar_helpers.pipeline.estimate``: each run's expected build time to stderr; the exit status."""
    parser = argparse.ArgumentParser(prog="python -m imuchar_helpers.pipeline.estimate",
                                     description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=Path, default=Path("data/runs.toml"))
    parser.add_argument("--out", type=Path, default=Path("reports"))
    args = parser.parse_args(argv)
    try:
        for line in estimate(args.runs, args.out):
            sys.stderr.write(line + "\n")
    except ImucharError:
        return 0  # the plan step reports a bad manifest in one line
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
