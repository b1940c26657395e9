"""Chapter 5's simulation and round trip: each parameter set simulated, its terms recovered and judged.

Part of :mod:`imuchar_helpers.chapters.model`: the simulation of one stationary record
per (device, parameter set) and what the Allan helpers recover from it, and the
round trip's verdicts (the conventions are in that module's docstring).

Memory: a record at the run's own length and rate is simulated by
:meth:`~imuchar_helpers.analysis.gyro_model.GyroModel.simulate_static`, which
above ``STREAM_ABOVE_SAMPLES`` samples writes it block by block into a
memory-mapped scratch file (removed when the record is dropped, here at the end
of :func:`simulate_and_recover`); only the device's own axes are simulated, and
every statistic of the record is taken in blocks, so a 24 h, 1 kHz record adds
no full-length array of anonymous memory.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
import pandas as pd

import imuchar_helpers.progress as progress
from imuchar_helpers.analysis.allan import AllanResult
from imuchar_helpers.analysis.gyro_model import ARW_PER_N, STREAM_ABOVE_SAMPLES, GyroModel, GyroParams
from imuchar_helpers.analysis.noise_terms import report_terms
from imuchar_helpers.analysis.windowed import BLOCK, block_mean_std, block_starts
from imuchar_helpers.chapters.model.measured import DeviceModel
from imuchar_helpers.chapters.model.settings import (
    CONFIDENCE,
    ESTIMATORS,
    TERMS,
    ChapterSettings,
    adev_of,
    derived_seed,
)
from imuchar_helpers.errors import ImucharError
from imuchar_helpers.terms import Term, plain
from imuchar_helpers.units import AXES


@dataclass(frozen=True, eq=False)
class Simulation:
    """One simulated record of a device from one parameter set, and what the Allan helpers make of it.

    Attributes
    ----------
    device, source : str
        Device id and parameter set ("datasheet" or "measured").
    seed : int
        The seed that reproduces the record (``GyroModel(params).simulate_static(duration, fs, seed=seed)``).
    params : GyroParams
        The parameters simulated.
    fs_hz, duration_s : float
        Rate (Hz) and length (s) simulated.
    adev : AllanResult
        Allan deviation of the record (3 channels, deg/s).
    terms : mapping of str to tuple of TermSet
        Per estimator ("fit", "slope"), the terms of x, y, z.
    mean_deg_s, std_deg_s : (3,) numpy.ndarray
        Record mean and sample standard deviation per axis, deg/s.
    max_abs_deg_s : float
        Largest |output| of the record, deg/s (against the range: saturation).
    axes : tuple of str
        The axes kept (the device's gyro axes): the channels of ``adev``, ``terms``, mean and std.
    """

    device: str
    source: str
    seed: int
    params: GyroParams
    fs_hz: float
    duration_s: float
    adev: AllanResult
    terms: Mapping
    mean_deg_s: np.ndarray
    std_deg_s: np.ndarray
    max_abs_deg_s: float
    axes: tuple = AXES


def simulate_and_recover(params: GyroParams, duration_s: float, fs: float, *, seed: int, device: str = "sim",
                         source: str = "datasheet", axes: Sequence[str] = AXES,
                         stream_above: int = STREAM_ABOVE_SAMPLES) -> Simulation:
    """Simulate a stationary record and recover its noise terms with both estimators.

    Parameters
    ----------
    params : GyroParams
        The model.
    duration_s : float
        Record length, s.
    fs : float
        Rate, Hz.
    seed : int
        Seed of this record.
    device, source : str
        Labels.
    axes : sequence of str
        The axes to simulate and keep of the model's three (a device's gyro axes); each axis is its own
        stream, so an axis reads the same whichever others are simulated.
    stream_above : int
        Records of more samples are simulated block by block into a memory-mapped scratch file
        (:meth:`GyroModel.simulate_static`); tests pass a small value.
    """
    with progress.step(f"simulate {device} ({source} set)", samples=len(axes) * int(round(duration_s * fs))):
        sim = GyroModel(params).simulate_static(duration_s, fs, seed=seed, keep_components=False, axes=tuple(axes),
                                                stream_above=stream_above)
    rate = np.asarray(sim.rate_deg_s)
    adev = adev_of(rate, fs)
    terms = {name: tuple(fn(adev, rate_unit="deg/s", channel=i) for i in range(len(axes)))
             for name, fn in ESTIMATORS.items()}
    moments = np.array([block_mean_std(rate[:, i]) for i in range(rate.shape[1])])  # in blocks: no n×3 temporaries
    largest = max(max(float(rate[s:s + BLOCK].max()), -float(rate[s:s + BLOCK].min()))
                  for s in block_starts(rate.shape[0], BLOCK))
    duration = sim.duration_s
    del rate, sim  # a streamed record's scratch file goes with it
    return Simulation(device, source, int(seed), params, float(fs), duration, adev, terms, moments[:, 0],
                      moments[:, 1], largest, tuple(axes))


def simulate_sources(model: DeviceModel, settings: ChapterSettings) -> dict:
    """Simulate each parameter set of ``model`` (seeds from :func:`derived_seed`); ``{source: Simulation}``."""
    return {
        source: simulate_and_recover(
            model.params[source], *settings.for_device(model.device),
            seed=derived_seed(settings.seed, model.device, source), device=model.device, source=source, axes=model.axes,
        )
        for source in model.sources
    }


def quantizer_arw_deg_rt_hr(resolution_deg_s: float, fs: float) -> float:
    """ARW-equivalent of rounding each rate sample to the LSB, deg/√h.

    Rounding adds an error uniform on ±LSB/2 (variance q²/12), white from
    sample to sample when the input noise spans more than about one LSB
    (Widrow). White rate noise of sample variance q²/12 at ``fs`` has density
    N_q = q/√(12·fs) deg/√s, so ARW_q = 60·q/√(12·fs).

    Parameters
    ----------
    resolution_deg_s : float
        LSB q, deg/s (0: no quantizer).
    fs : float
        Sampling rate, Hz.
    """
    return ARW_PER_N * float(resolution_deg_s) / math.sqrt(12.0 * float(fs))


def expected_terms(params: GyroParams, fs: float) -> dict:
    """What each term should read in a simulated record: ``{axis: {term: (input, expected)}}``.

    The expected ARW is √(ARW² + ARW_q²) with ARW_q from
    :func:`quantizer_arw_deg_rt_hr`; bias instability and RRW are expected as
    put in. Values in the units of :data:`TERMS`.
    """
    arw_q = quantizer_arw_deg_rt_hr(params.resolution_deg_s, fs)
    out = {}
    for i, axis in enumerate(AXES):
        row = {}
        for key, (_, _, _, attr) in TERMS.items():
            value = float(getattr(params, attr)[i])
            expected = math.hypot(value, arw_q) if key == "arw_deg_rt_hr" else value
            row[key] = (value, expected)
        out[axis] = row
    return out


def judge(expected: float, term: Term) -> tuple[bool, str]:
    """Pass or fail one recovered term against the value expected in the record.

    Parameters
    ----------
    expected : float
        The value expected (0 for an absent term), in the term's unit.
    term : Term
        The recovered term with its bounds, same unit.

    Returns
    -------
    (passed, verdict) : (bool, str)
        ``verdict`` is one of "inside the bounds", "outside the bounds",
        "not resolved, within the upper bound", "not resolved, upper bound below
        the input", "absent, not detected", "absent, but detected".
    """
    if expected == 0:
        if not term.resolved:
            return True, "absent, not detected"
        if term.lower is not None and term.lower <= 0:
            return True, "inside the bounds"
        return False, "absent, but detected"
    if not term.resolved:
        if term.upper is not None and expected <= term.upper:
            return True, "not resolved, within the upper bound"
        return False, "not resolved, upper bound below the input"
    if term.lower is None or term.upper is None:
        return False, "no bounds to test against"
    inside = term.lower <= expected <= term.upper
    return inside, "inside the bounds" if inside else "outside the bounds"


def round_trip_table(simulations: Sequence[Simulation], *, estimator: str) -> pd.DataFrame:
    """Every term put in against the term recovered, with bounds and a pass or fail.

    Parameters
    ----------
    simulations : sequence of Simulation
        From :func:`simulate_sources` (any devices and sources).
    estimator : {"fit", "slope"}
        Which recovered terms to judge.

    Returns
    -------
    pandas.DataFrame
        One row per (device, source, axis, term): ``input`` (the parameter),
        ``expected`` (what the record should read, see :func:`expected_terms`),
        ``recovered``, ``lower``, ``upper`` (NaN when absent), ``pass`` (bool),
        ``verdict`` and ``unit``.
    """
    if estimator not in ESTIMATORS:
        raise ImucharError(f"estimator={estimator!r} is not known; use one of {', '.join(ESTIMATORS)}")
    rows = []
    for sim in simulations:
        expected = expected_terms(sim.params, sim.fs_hz)
        for i, axis in enumerate(sim.axes):
            report = report_terms(sim.terms[estimator][i])
            for key, (_, name, unit, _) in TERMS.items():
                term = report[key]
                value_in, value_expected = expected[axis][key]
                passed, verdict = judge(value_expected, term)
                rows.append({
                    "device": sim.device, "source": sim.source, "estimator": estimator, "axis": axis, "term": name,
                    "unit": unit, "input": value_in, "expected": value_expected,
                    "recovered": np.nan if term.value is None else term.value,
                    "lower": np.nan if term.lower is None else term.lower,
                    "upper": np.nan if term.upper is None else term.upper,
                    "pass": bool(passed), "verdict": verdict, "seed": sim.seed,
                })
    return pd.DataFrame(rows)


def round_trip_metrics(models: Sequence[DeviceModel], simulations: Mapping, estimator: str) -> dict:
    """The ``model`` metrics: ``{device: {"input": {source: params}, "recovered": {source: {axis: {term: ...}}}}}``.

    Each recovered term carries ``value``, ``lower``, ``upper``, ``pass``,
    plus ``input``, ``expected`` and ``verdict``; ``recovered_by_estimator``
    holds the same for both estimators and ``seeds`` each record's seed.
    """
    out = {}
    for model in models:
        sims = simulations[model.device]
        by_estimator = {}
        for name in ESTIMATORS:
            table = round_trip_table(list(sims.values()), estimator=name)
            nested: dict = {}
            for row in table.to_dict("records"):
                key = next(k for k, v in TERMS.items() if v[1] == row["term"])
                nested.setdefault(row["source"], {}).setdefault(row["axis"], {})[key] = {
                    "value": plain(row["recovered"]),
                    "lower": plain(row["lower"]),
                    "upper": plain(row["upper"]),
                    "pass": bool(row["pass"]),
                    "input": float(row["input"]),
                    "expected": float(row["expected"]),
                    "verdict": row["verdict"],
                }
            by_estimator[name] = nested
        out[model.device] = {
            "input": {source: model.params[source].to_dict() for source in model.sources},
            "recovered": by_estimator[estimator],
            "recovered_by_estimator": by_estimator,
            "estimator": estimator,
            "confidence": CONFIDENCE,
            "measured_from": model.measured_from,
            "seeds": {source: sim.seed for source, sim in sims.items()},
            "duration_s": next(iter(sims.values())).duration_s,
            "fs_hz": next(iter(sims.values())).fs_hz,
        }
    return out


#: The band the simulated "measured" curve is held to: the published model's ADEV inside the simulated point's own
#: confidence interval (the chapter's 95 %), checked on the fitted τ up to a tenth of the record, where each octave
#: point keeps about ten or more equivalent degrees of freedom.
AGREEMENT_MAX_SHARE_OF_RECORD = 0.1


def published_agreement(models: Sequence[DeviceModel], simulations: Mapping) -> list[dict]:
    """The measured set's simulated Allan deviation against the published model's, per device and axis.

    Over the τ the Allan chapter fitted (up to :data:`AGREEMENT_MAX_SHARE_OF_RECORD` of the record): the largest
    and median |σ_sim/σ_model − 1|, and at how many of those τ the model's ADEV (every term, the Gauss-Markov
    processes and the quantizer's LSB²/12 included: :meth:`GyroParams.allan_variance`) lies inside the simulated
    point's confidence interval.
    """
    out = []
    for model in models:
        sim = simulations.get(model.device, {}).get("measured")
        if sim is None:
            continue
        p = model.params["measured"]
        tau = sim.adev.tau_s
        for j, axis in enumerate(model.axes):
            lo, hi = (model.fit_tau_s or {}).get(axis, (float(tau[0]), float(tau[-1])))
            hi = min(hi, AGREEMENT_MAX_SHARE_OF_RECORD * sim.duration_s)
            pick = (tau >= lo * (1 - 1e-9)) & (tau <= hi * (1 + 1e-9))
            if not pick.any():
                continue

            def column(a):
                return (a[:, j] if a.ndim == 2 else a)[pick]

            adev, lower, upper = column(sim.adev.adev), column(sim.adev.lower), column(sim.adev.upper)
            want = np.sqrt(p.allan_variance(tau[pick], sim.fs_hz, axis=AXES.index(axis)))
            off = np.abs(adev / want - 1.0)
            out.append({"device": model.device, "axis": axis, "tau_s": [float(tau[pick][0]), float(tau[pick][-1])],
                        "points": int(pick.sum()),
                        "inside_band": int(np.count_nonzero((want >= lower) & (want <= upper))),
                        "largest_rel_error": float(off.max()), "median_rel_error": float(np.median(off)),
                        "gauss_markov_terms": len(p.gauss_markov[AXES.index(axis)]), "confidence": CONFIDENCE})
    return out
