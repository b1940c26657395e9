"""Does vibration change the gyro bias? A weighted regression of the run means on the excitation level."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np
from scipy import stats

from imuchar_helpers.analysis.vibration.checks import float_array
from imuchar_helpers.errors import ImucharError

__all__ = ["LineFit", "SensitivityResult", "vibration_sensitivity"]


@dataclass(frozen=True)
class LineFit:
    """A weighted straight-line fit ``y = intercept + slope·level``.

    Attributes
    ----------
    slope : float
        Per g_rms, in the unit of y (deg/s per g_rms for a gyro bias).
    slope_se : float
        Standard error of the slope, same unit.
    slope_ci95 : tuple of float
        95 % interval (low, high).
    intercept : float
        Value at 0 g_rms, unit of y.
    chi2 : float
        Weighted residual sum of squares.
    dof : int
        Points minus 2.
    scale : float
        Birge ratio applied to the propagated errors, ``max(1, √(chi2/dof))``.
    verdict : str
        ``"distinguishable from zero"`` when the 95 % interval excludes zero,
        else ``"not distinguishable from zero"``.
    """

    slope: float
    slope_se: float
    slope_ci95: tuple[float, float]
    intercept: float
    chi2: float
    dof: int
    scale: float
    verdict: str

    def to_dict(self) -> dict:
        """The fit as plain JSON types."""
        return {
            "slope": self.slope,
            "slope_se": self.slope_se,
            "slope_ci95": list(self.slope_ci95),
            "intercept": self.intercept,
            "chi2": self.chi2,
            "dof": self.dof,
            "scale": self.scale,
            "verdict": self.verdict,
        }


def _weighted_line(level, y, se, where: str) -> LineFit:
    if np.any(se <= 0):
        bad = level[se <= 0][0]
        raise ImucharError(
            f"{where}: the point at {bad:g} g_rms has zero uncertainty (std = 0 or n_eff = 0); check its data"
        )
    weight = 1.0 / se**2
    design = np.column_stack([np.ones_like(level), level])
    normal = design.T @ (design * weight[:, None])
    covariance = np.linalg.inv(normal)
    intercept, slope = covariance @ (design.T @ (weight * y))
    residual = y - (intercept + slope * level)
    chi2 = float(np.sum(weight * residual**2))
    dof = int(level.size - 2)
    scale = max(1.0, float(np.sqrt(chi2 / dof))) if dof > 0 else 1.0
    slope_se = float(np.sqrt(covariance[1, 1]) * scale)
    # Known errors give a normal interval; once the scatter has inflated them,
    # the error is itself estimated from dof points, hence Student's t.
    quantile = float(stats.t.ppf(0.975, dof)) if scale > 1.0 else float(stats.norm.ppf(0.975))
    low, high = float(slope - quantile * slope_se), float(slope + quantile * slope_se)
    # The verdict follows the interval: with few points and inflated errors,
    # "|slope| > 2 se" would call a slope significant whose 95 % interval
    # (Student's t, dof = points - 2) still contains zero.
    verdict = "distinguishable from zero" if (low > 0.0 or high < 0.0) else "not distinguishable from zero"
    return LineFit(
        slope=float(slope),
        slope_se=slope_se,
        slope_ci95=(low, high),
        intercept=float(intercept),
        chi2=chi2,
        dof=dof,
        scale=scale,
        verdict=verdict,
    )


@dataclass(frozen=True)
class SensitivityResult:
    """How the gyro bias and noise change with vibration level.

    Attributes
    ----------
    levels_grms : tuple of float
        Excitation level of each point, g_rms (0 for the baseline if given).
    bias : LineFit
        Mean rate vs level: ``bias.slope`` is the vibration sensitivity in
        deg/s per g_rms (unit of the means per g_rms).
    noise : LineFit
        Std vs level, deg/s per g_rms.
    bias_change_deg_s : tuple of float or None
        Each run's mean minus the baseline mean, deg/s (None without a baseline).
    bias_change_se_deg_s : tuple of float or None
        Their standard errors, √(sem_run² + sem_baseline²), deg/s.
    includes_baseline : bool
        Whether the baseline entered the fit as a point at 0 g_rms.
    """

    levels_grms: tuple[float, ...]
    bias: LineFit
    noise: LineFit
    bias_change_deg_s: tuple[float, ...] | None
    bias_change_se_deg_s: tuple[float, ...] | None
    includes_baseline: bool

    @property
    def slope_deg_s_per_grms(self) -> float:
        """Bias sensitivity, deg/s per g_rms."""
        return self.bias.slope

    @property
    def slope_se_deg_s_per_grms(self) -> float:
        """Its standard error, deg/s per g_rms."""
        return self.bias.slope_se

    @property
    def verdict(self) -> str:
        """The bias verdict: distinguishable from zero or not."""
        return self.bias.verdict

    def to_dict(self) -> dict:
        """The sensitivity as plain JSON types: the bias and noise slopes with their fits."""
        return {
            "levels_grms": [float(v) for v in self.levels_grms],
            "bias_slope_deg_s_per_grms": self.bias.slope,
            "bias_slope_se_deg_s_per_grms": self.bias.slope_se,
            "bias_slope_ci95_deg_s_per_grms": list(self.bias.slope_ci95),
            "bias_intercept_deg_s": self.bias.intercept,
            "bias_verdict": self.bias.verdict,
            "bias_fit": self.bias.to_dict(),
            "noise_slope_deg_s_per_grms": self.noise.slope,
            "noise_slope_se_deg_s_per_grms": self.noise.slope_se,
            "noise_slope_ci95_deg_s_per_grms": list(self.noise.slope_ci95),
            "noise_verdict": self.noise.verdict,
            "noise_fit": self.noise.to_dict(),
            "bias_change_deg_s": None if self.bias_change_deg_s is None else [float(v) for v in self.bias_change_deg_s],
            "bias_change_se_deg_s": None
            if self.bias_change_se_deg_s is None
            else [float(v) for v in self.bias_change_se_deg_s],
            "includes_baseline": self.includes_baseline,
        }


def _baseline_triplet(baseline, where: str) -> tuple[float, float, float]:
    if isinstance(baseline, Mapping):
        try:
            triplet = (baseline["mean"], baseline["std"], baseline["n_eff"])
        except KeyError as exc:
            raise ImucharError(f"{where}: baseline lacks key {exc}; give 'mean', 'std' and 'n_eff'") from None
    else:
        triplet = tuple(baseline)
        if len(triplet) != 3:
            raise ImucharError(f"{where}: baseline has {len(triplet)} values; give (mean, std, n_eff)")
    values = float_array(triplet, "baseline", where)
    return float(values[0]), float(values[1]), float(values[2])


def vibration_sensitivity(levels_grms, means, stds, n_eff, *, baseline=None) -> SensitivityResult:
    """Linear sensitivity of the gyro bias (and noise) to the vibration level.

    Each run contributes its mean rate with standard error ``std/√n_eff``
    (samples are correlated, see :func:`effective_sample_size`) and its std
    with standard error ``std/√(2(n_eff - 1))`` (normal approximation). A
    weighted least-squares line is fitted against the level in g_rms. When the
    points scatter more than their errors allow (χ²/dof > 1) the errors are
    scaled by the Birge ratio √(χ²/dof) and the 95 % interval uses Student's t
    with dof = points - 2; otherwise the normal quantile 1.96 is used. The
    slope is called distinguishable from zero when that interval excludes
    zero (with unscaled errors, ``|slope| > 1.96·se``).

    Parameters
    ----------
    levels_grms : array_like
        Excitation level of each run, g_rms.
    means : array_like
        Mean rate of each run, deg/s (or any unit; the slope is that unit per g_rms).
    stds : array_like
        Standard deviation of each run, same unit.
    n_eff : array_like
        Effective sample size of each run.
    baseline : mapping or (mean, std, n_eff), optional
        The quiescent reference, added as a point at 0 g_rms; run bias changes
        are reported relative to it.

    Returns
    -------
    SensitivityResult
    """
    where = "vibration_sensitivity"
    level = float_array(levels_grms, "levels_grms", where)
    mean = float_array(means, "means", where)
    std = float_array(stds, "stds", where)
    neff = float_array(n_eff, "n_eff", where)
    sizes = {level.size, mean.size, std.size, neff.size}
    if len(sizes) != 1:
        raise ImucharError(
            f"{where}: levels_grms, means, stds and n_eff have {level.size}, {mean.size}, {std.size} and "
            f"{neff.size} values; give one per run"
        )
    if np.any(std < 0) or np.any(neff < 1):
        raise ImucharError(f"{where}: stds must be >= 0 and n_eff >= 1; check the per-run statistics")
    sem = std / np.sqrt(neff)
    change = change_se = None
    if baseline is not None:
        base_mean, base_std, base_neff = _baseline_triplet(baseline, where)
        if base_std < 0 or base_neff < 1:
            raise ImucharError(f"{where}: baseline std must be >= 0 and n_eff >= 1")
        base_sem = base_std / np.sqrt(base_neff)
        change = tuple(float(v) for v in mean - base_mean)
        change_se = tuple(float(v) for v in np.sqrt(sem**2 + base_sem**2))
        level = np.concatenate([[0.0], level])
        mean = np.concatenate([[base_mean], mean])
        std = np.concatenate([[base_std], std])
        neff = np.concatenate([[base_neff], neff])
        sem = np.concatenate([[base_sem], sem])
    if level.size < 2 or np.unique(level).size < 2:
        raise ImucharError(
            f"{where}: a slope needs at least two distinct levels; got {sorted(set(level.tolist()))} g_rms "
            "(add runs or the quiescent baseline)"
        )
    std_se = std / np.sqrt(2.0 * np.maximum(neff - 1.0, 1.0))
    return SensitivityResult(
        levels_grms=tuple(float(v) for v in level),
        bias=_weighted_line(level, mean, sem, where),
        noise=_weighted_line(level, std, std_se, where),
        bias_change_deg_s=change,
        bias_change_se_deg_s=change_se,
        includes_baseline=baseline is not None,
    )
