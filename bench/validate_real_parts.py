"""The selected noise model on real parts: three ADIS16405 units and the Samsung S5 phone, beside a peer estimator.

For every axis of every record in ``../shared/data`` (skipped where absent) it prints and writes, as markdown:
the fitted range, the trust level and the model's largest misfit against the measured curve's 68 % band
(over the fitted points with at least 10 degrees of freedom), N against the −½ line at τ = 1 s, B against the
flat floor's limit (floor / 0.6643, the floor the curve's minimum where its EDF is at least 20), the overbound's
N against the published N and its tightness; the same for the slope method and for the PyPI package
``allan-variance`` (relative-error weighted NNLS of the five IEEE 952 terms on its own curve; pinned in the lock
as the peer of the tests and of ``make validate``, skipped where it is not installed).
Then the agreement of the three ADIS units per axis: the spread (max/min − 1) of N and of B.

Usage::

    python bench/validate_real_parts.py [--out imuchar_helpers/data/real_parts_validation.md] [--units 2,3,4]
"""

from __future__ import annotations

import argparse
import gzip
import math
import sys
import time
from pathlib import Path

import numpy as np

from imuchar_helpers.analysis.allan import allan_deviation
from imuchar_helpers.analysis.noise_model import fit_selected_model, overbound
from imuchar_helpers.analysis.noise_terms import BIAS_INSTABILITY_FACTOR, slope_method
from imuchar_helpers.analysis.periodic_lines import find_periodic_lines

ROOT = Path(__file__).resolve().parents[1]
SHARED = ROOT.parent / "shared" / "data"
G = 9.80665
CHANNELS = ("gyro x", "gyro y", "gyro z", "accel x", "accel y", "accel z")


def _peer(rate: np.ndarray, fs: float):
    try:
        import allan_variance
    except ImportError:
        return None
    tau, avar = allan_variance.compute_avar(rate, 1.0 / fs)
    params, _ = allan_variance.estimate_parameters(tau, avar, effects=["quantization", "white", "flicker", "walk",
                                                                       "ramp"])
    return {"N": float(params["white"]), "B": float(params["flicker"]), "K": float(params["walk"])}


def _pct(x):
    return "—" if x is None or not math.isfinite(x) else f"{100 * x:+.1f}%"


def _ratio(x):
    return "—" if x is None or not math.isfinite(x) else f"{x:.2f}"


def analyse(name: str, rate: np.ndarray, fs: float, channel: str, unit_scale: float) -> dict:
    result = allan_deviation(rate, fs, taus="dense", noise_model="auto")
    start = time.perf_counter()
    lines = find_periodic_lines(rate, fs)  # the chapter's path: the spectrum's lines, then the model
    model = fit_selected_model(result, fs=fs, lines=lines,
                               rate_unit="deg/s" if channel.startswith("gyro") else "m/s²")
    seconds = time.perf_counter() - start
    bound = overbound(result, model)
    slope = slope_method(result, rate_unit="deg/s" if channel.startswith("gyro") else "m/s²")
    line_1s = float(np.exp(np.interp(0.0, np.log(result.tau_s), np.log(result.adev))))
    floor = float(np.min(result.adev[result.edf >= 20]))
    b_limit = floor / BIAS_INSTABILITY_FACTOR
    n = model.terms["N"].value if "N" in model.terms else None
    b = model.terms["B"].value if "B" in model.terms else None
    peer = _peer(rate, fs)
    slope_n, slope_b = slope["N"].value, slope["B"].value
    return {
        "record": name, "channel": channel, "range": model.tau_range_s, "trust": model.trust.level,
        "misfit": model.trust.band_misfit,
        "model": "+".join(list(model.terms) + [f"GM{k + 1}" for k in range(len(model.gauss_markov))]
                          + (["LP"] if model.output_filter else []) + [f"SIN{k + 1}" for k in range(len(model.lines))]),
        "lines": ", ".join(f"{line.freq_hz:.3g} Hz" for line in model.lines) or "—",
        "N": n, "line": line_1s, "N_err": None if n is None else n / line_1s - 1.0, "B": b,
        "B_ratio": None if b is None else b / b_limit,
        "slope_N_err": None if slope_n is None else slope_n / line_1s - 1.0,
        "slope_B_ratio": None if slope_b is None else slope_b / b_limit,
        "peer_N_err": None if peer is None else peer["N"] / line_1s - 1.0,
        "peer_B_ratio": None if peer is None else peer["B"] / b_limit,
        "ob_N": None if n is None or "N" not in bound.terms else bound.terms["N"].value / n,
        "tightness": bound.tightness, "seconds": seconds, "scale": unit_scale,
    }


def records(units):
    for u in units:
        path = SHARED / "adis16405_replicates" / f"adis16405_imu{u}_100Hz.csv.gz"
        if not path.exists():
            print(f"skip: {path} absent", file=sys.stderr)
            continue
        with gzip.open(path, "rt") as f:
            data = np.loadtxt(f, delimiter=",", comments="#", skiprows=2, usecols=(1, 2, 3, 4, 5, 6))
        data[:, 3:] *= G
        for k, channel in enumerate(CHANNELS):
            yield f"ADIS16405 imu{u}", data[:, k], 100.0, channel
    phone = SHARED / "samsung_s5_static" / "samsung_galaxy_s5_static_10Hz.csv.gz"
    if phone.exists():
        with gzip.open(phone, "rt") as f:
            data = np.loadtxt(f, delimiter=",", comments="#", skiprows=2, usecols=(7, 8, 9))
        for k, axis in enumerate("xyz"):
            yield "Samsung S5", data[:, k] * 180.0 / math.pi, 10.0, f"gyro {axis}"


def markdown(rows: list[dict], peer: bool) -> str:
    lines = [
        "# Real parts: the selected noise model against the measured curve (`bench/validate_real_parts.py`)",
        "",
        "Per axis: the fitted range; the trust level (fits: χ² passes; approximate: within 25 % of the 68 % band; "
        "misfit: beyond, and the chapter then publishes the slope method's readings); the model's largest misfit "
        "outside the band; N against the −½ line at τ = 1 s; B over the floor's limit (floor/0.6643, ≤ 1 allowed); "
        "the overbound's N over the published N and its tightness (largest overbound ADEV over the measured upper "
        "bound). SIN terms are periodic lines found in the spectrum (frequencies in the lines column). "
        "Gyros in deg/s, accelerometers in m/s² (the ADIS accelerometers sit near one LSB and have no clean "
        "−½ line)." + ("" if peer else " The peer columns are empty: `allan-variance` is not installed here."),
        "",
        "| record | channel | model | lines | fitted τ, s | trust | misfit | N vs line | B / limit | slope N "
        "| slope B / limit | peer N | peer B / limit | overbound N × | tightness |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        lines.append(
            f"| {r['record']} | {r['channel']} | {r['model']} | {r['lines']} | {r['range'][0]:.3g}–{r['range'][1]:.4g} "
            f"| {r['trust']} "
            f"| {100 * r['misfit']:.0f}% | {_pct(r['N_err'])} | {_ratio(r['B_ratio'])} | {_pct(r['slope_N_err'])} "
            f"| {_ratio(r['slope_B_ratio'])} | {_pct(r['peer_N_err'])} | {_ratio(r['peer_B_ratio'])} "
            f"| {_ratio(r['ob_N'])} | {_ratio(r['tightness'])} |")
    adis = [r for r in rows if r["record"].startswith("ADIS")]
    if adis:
        lines += ["", "Agreement of the ADIS16405 units (max/min − 1 over the units; N from the model, B where "
                      "selected):", "",
                  "| channel | units | N spread | B spread | trust |", "|---|---|---|---|---|"]
        for channel in CHANNELS:
            group = [r for r in adis if r["channel"] == channel]
            ns = [r["N"] for r in group if r["N"]]
            bs = [r["B"] for r in group if r["B"]]
            spread = lambda v: f"{100 * (max(v) / min(v) - 1):.0f}%" if len(v) > 1 else "—"  # noqa: E731
            lines.append(f"| {channel} | {len(group)} | {spread(ns)} | {spread(bs)} | "
                         f"{', '.join(r['trust'] for r in group)} |")
    return "\n".join(lines) + "\n"


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="imuchar_helpers/data/real_parts_validation.md", help="markdown to write ('' "
                                                                                               "for none)")
    parser.add_argument("--units", default="2,3,4", help="ADIS16405 units (2, 3, 4)")
    args = parser.parse_args(argv)
    rows = []
    for name, rate, fs, channel in records([int(u) for u in args.units.split(",") if u]):
        row = analyse(name, rate, fs, channel, 1.0)
        rows.append(row)
        print(f"{name} {channel}: {row['model']} over {row['range'][0]:.3g}–{row['range'][1]:.4g} s, {row['trust']} "
              f"(misfit {100 * row['misfit']:.0f} %), N {_pct(row['N_err'])} of the line, B/limit "
              f"{_ratio(row['B_ratio'])}, peer N {_pct(row['peer_N_err'])} B/limit {_ratio(row['peer_B_ratio'])}, "
              f"overbound N ×{_ratio(row['ob_N'])}, {row['seconds']:.1f} s", flush=True)
    if not rows:
        print("no real records found under ../shared/data: nothing to validate", file=sys.stderr)
        return 0
    try:
        import allan_variance  # noqa: F401
        peer = True
    except ImportError:
        peer = False
    text = markdown(rows, peer)
    print(text)
    if args.out:
        (ROOT / args.out).write_text(text, encoding="utf-8")
    gyro = [r for r in rows if r["channel"].startswith("gyro") and r["record"].startswith("ADIS")]
    failures = [f"{r['record']} {r['channel']}" for r in gyro
                if r["N_err"] is None or abs(r["N_err"]) > 0.08 or (r["B_ratio"] or 0) > 1.1 or r["misfit"] > 0.25]
    if failures:
        print("missed on: " + ", ".join(failures), file=sys.stderr)
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
