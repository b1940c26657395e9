"""The golden metrics.json of the replica static run: what a snapshot keeps, how two are compared, how one is refreshed.

The snapshot is the run's merged ``metrics.json`` without ``provenance`` (the
commit and the package versions change with every commit, not with the
numbers). Numbers are compared with a relative tolerance that fits how well
each is conditioned, everything else (names, selections, verdicts, counts) exactly:

* published values, intervals and every other number: ``RTOL`` (1e-6). Across
  machines they agree to about 5e-9 (an AMD EPYC against the snapshot's machine);
* the noise model's diagnostics, every number under ``candidates`` and the
  ``chi2``, ``criterion`` and ``p_value`` of a fit: ``RTOL_DIAGNOSTIC`` (1e-3).
  A candidate that is not selected may be ill-conditioned (a Gauss-Markov time at
  the edge of its range, two nearly collinear terms), and the optimizer stops on
  its flat χ² valley at a point that depends on the CPU's floating-point kernels:
  the same snapshot gave χ² 898.4117 on an AMD EPYC against 898.4204 (1.6e-5).
  1e-3 is sixty times that, and still far below what any change of the model, its
  weights or its data moves a χ² by.

Refresh it after a change you meant, and commit the file with the change::

    make golden                       # builds the report, then runs the line below
    .venv/bin/python tests/golden.py update reports/replica-static/metrics.json
"""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path

GOLDEN = Path(__file__).resolve().parent / "golden" / "replica-static.metrics.json"
#: Top-level keys that describe how a report was built, not what it measured.
VOLATILE = ("provenance",)
RTOL = 1e-6
ATOL = 1e-12
#: Tolerance of the noise model's diagnostics (see the module's docstring).
RTOL_DIAGNOSTIC = 1e-3
#: Keys whose numbers are diagnostics wherever they sit, and keys under which every number is one.
DIAGNOSTIC_KEYS = ("chi2", "criterion", "p_value")
DIAGNOSTIC_SUBTREES = ("candidates",)


def snapshot(document: dict) -> dict:
    return {key: value for key, value in document.items() if key not in VOLATILE}


def differences(got, want, path: str = "", *, limit: int = 20) -> list[str]:
    """Where ``got`` differs from ``want``: numbers beyond RTOL/ATOL, anything else unequal (at most ``limit``)."""
    out: list[str] = []

    def walk(a, b, where, rtol=RTOL):
        if len(out) >= limit:
            return
        if isinstance(a, dict) and isinstance(b, dict):
            for key in sorted(set(a) | set(b)):
                if key not in a or key not in b:
                    out.append(f"{where}[{key!r}]: {'missing' if key not in a else 'not in the golden file'}")
                else:
                    loose = key in DIAGNOSTIC_KEYS or key in DIAGNOSTIC_SUBTREES
                    walk(a[key], b[key], f"{where}[{key!r}]", RTOL_DIAGNOSTIC if loose else rtol)
        elif isinstance(a, list) and isinstance(b, list) and len(a) == len(b):
            for i, (x, y) in enumerate(zip(a, b)):
                walk(x, y, f"{where}[{i}]", rtol)
        elif (isinstance(a, (int, float)) and isinstance(b, (int, float))
              and not isinstance(a, bool) and not isinstance(b, bool)):
            if not math.isclose(a, b, rel_tol=rtol, abs_tol=ATOL):
                out.append(f"{where}: {a!r}, golden {b!r}")
        elif a != b:
            out.append(f"{where}: {str(a)[:80]!r}, golden {str(b)[:80]!r}")

    walk(got, want, path)
    return out


def update(metrics_path: Path) -> Path:
    document = json.loads(Path(metrics_path).read_text(encoding="utf-8"))
    if document.get("run_id") != "replica-static":
        raise SystemExit(f"{metrics_path}: run_id is {document.get('run_id')!r}, not 'replica-static'; build the "
                         "default manifest")
    GOLDEN.parent.mkdir(parents=True, exist_ok=True)
    GOLDEN.write_text(json.dumps(snapshot(document), indent=2, sort_keys=True, ensure_ascii=False) + "\n",
                      encoding="utf-8")
    return GOLDEN


if __name__ == "__main__":
    if len(sys.argv) != 3 or sys.argv[1] != "update":
        raise SystemExit("usage: python tests/golden.py update reports/replica-static/metrics.json")
    print("golden snapshot written: "
          f"{update(Path(sys.argv[2])).relative_to(Path.cwd()) if GOLDEN.is_relative_to(Path.cwd()) else GOLDEN}")
