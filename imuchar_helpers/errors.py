"""The project's one error type.

Bad input anywhere in the pipeline raises :class:`ImucharError` with a single
line that names the file, the line or column, and the fix. The build script
prints that line (and nothing else) and exits non-zero.
"""

from __future__ import annotations


class ImucharError(Exception):
    """An input problem the user can fix, described in one line."""

    def __init__(self, message: str):
        message = " ".join(str(message).split())  # always one line
        super().__init__(message)


def positive_number(value, name: str) -> float:
    """``value`` as a float, or an ImucharError naming ``name`` when it is not a positive finite number.

    The one check behind every sampling rate, duration and physical parameter the
    helpers accept (``fs``, ``update_rate_hz``, ``damping``, ...).
    """
    import math

    try:
        number = float(value)
    except (TypeError, ValueError):
        raise ImucharError(f"{name} is not a number ({value!r}); pass a positive number") from None
    if not math.isfinite(number) or number <= 0:
        raise ImucharError(f"{name} must be a positive finite number, got {value!r}")
    return number


def positive_rate(value, where: str, name: str = "fs") -> float:
    """A rate in Hz checked by :func:`positive_number`, named ``"{where}: {name} [Hz]"`` in its message.

    The one check behind every sampling, update or output rate (``fs``, ``fs_hz``, ``update_rate_hz``, ...).
    """
    return positive_number(value, f"{where}: {name} [Hz]")


class ImucharWarning(UserWarning):
    """Input looked suspicious and was repaired or flagged; the run went on."""
