"""The Allan deviation's result: :class:`AllanResult` (σ(τ), its bounds and EDF on a common τ grid)."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import pandas as pd

from imuchar_helpers.errors import ImucharError

__all__ = ["AllanResult"]


@dataclass(frozen=True, eq=False)
class AllanResult:
    """Allan deviation of one or more channels on a common τ grid.

    Per-τ quantities (``tau_s``, ``n_terms``) have shape ``(n_tau,)``.
    Per-estimate quantities (``adev``, ``lower``, ``upper``, ``edf``) have shape
    ``(n_tau,)`` for a 1-D input and ``(n_tau, n_channels)`` for a 2-D input.
    Arrays are read-only.

    Attributes
    ----------
    tau_s : numpy.ndarray
        Averaging times τ = m/fs, s.
    adev : numpy.ndarray
        Allan deviation σ(τ), in the unit of the input rate (deg/s, m/s², ...).
    lower, upper : numpy.ndarray
        χ² confidence bounds on σ(τ) at ``confidence``, same unit as ``adev``.
    n_terms : numpy.ndarray
        Number of second differences in each sum (N − 2m overlapping,
        ⌊N/m⌋ − 1 non-overlapping), integers.
    edf : numpy.ndarray
        Equivalent degrees of freedom used for the bounds (Greenhall).
    fs_hz : float
        Sampling rate of the input, Hz.
    confidence : float
        Two-sided confidence level of ``lower``/``upper`` (0.683 ≈ 1σ).
    overlapping : bool
        True for the overlapping estimator (NIST SP 1065 eq. 11), False for eq. 7.
    noise_model : str
        Noise type assumed for the EDF ("white", "flicker", ... or "auto").
    """

    tau_s: np.ndarray
    adev: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    n_terms: np.ndarray
    edf: np.ndarray
    fs_hz: float = float("nan")
    confidence: float = 0.683
    overlapping: bool = True
    noise_model: str = "white"
    m: np.ndarray = field(default=None, repr=False)

    def __post_init__(self):
        for name in ("tau_s", "adev", "lower", "upper", "n_terms", "edf", "m"):
            value = getattr(self, name)
            if value is None:
                value = np.round(self.tau_s * self.fs_hz).astype(np.int64)
            value = np.array(value, copy=True)
            value.setflags(write=False)
            object.__setattr__(self, name, value)

    @property
    def avar(self) -> np.ndarray:
        """Allan variance σ²(τ), in the input unit squared."""
        return self.adev**2

    @property
    def n_channels(self) -> int:
        """Number of channels (1 for a 1-D input)."""
        return 1 if self.adev.ndim == 1 else self.adev.shape[1]

    def channel(self, index: int) -> "AllanResult":
        """The 1-D result of one channel (column ``index`` of a 2-D input)."""
        if self.adev.ndim == 1:
            if index not in (0, -1):
                raise ImucharError(f"AllanResult.channel({index}): the result has one channel; use 0")
            return self
        if not -self.n_channels <= index < self.n_channels:
            raise ImucharError(
                f"AllanResult.channel({index}): the result has {self.n_channels} channels; use 0..{self.n_channels - 1}"
            )
        return AllanResult(
            tau_s=self.tau_s,
            adev=self.adev[:, index],
            lower=self.lower[:, index],
            upper=self.upper[:, index],
            n_terms=self.n_terms,
            edf=self.edf[:, index],
            fs_hz=self.fs_hz,
            confidence=self.confidence,
            overlapping=self.overlapping,
            noise_model=self.noise_model,
            m=self.m,
        )

    def to_frame(self, channel_names=None) -> pd.DataFrame:
        """Tidy table, one row per (channel, τ), for CSV export.

        Parameters
        ----------
        channel_names : sequence of str, optional
            One name per channel (e.g. ``("x", "y", "z")``). Defaults to
            ``"0"``, ``"1"``, ... .

        Returns
        -------
        pandas.DataFrame
            Columns ``channel``, ``tau_s`` (s), ``adev``, ``adev_lower``,
            ``adev_upper`` (input unit), ``n_terms``, ``edf``.
        """
        if channel_names is None:
            channel_names = [str(i) for i in range(self.n_channels)]
        elif isinstance(channel_names, str):
            channel_names = [channel_names]
        channel_names = list(channel_names)
        if len(channel_names) != self.n_channels:
            raise ImucharError(
                f"to_frame: got {len(channel_names)} channel names {channel_names} for "
                f"{self.n_channels} channels; pass one name per column"
            )
        frames = []
        for index, name in enumerate(channel_names):
            one = self.channel(index)
            frames.append(
                pd.DataFrame(
                    {
                        "channel": name,
                        "tau_s": one.tau_s,
                        "adev": one.adev,
                        "adev_lower": one.lower,
                        "adev_upper": one.upper,
                        "n_terms": one.n_terms.astype(np.int64),
                        "edf": one.edf,
                    }
                )
            )
        return pd.concat(frames, ignore_index=True)
