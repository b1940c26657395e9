"""The vocabulary of noise terms shared by every estimator and by the metrics contract.

:func:`plain` turns a number into what JSON can hold (a float, or None for a missing or non-finite one).

Examples
--------
>>> plain(0.5), plain(float("inf")), plain(None)
(0.5, None, None)
"""

from __future__ import annotations

import math


def plain(x) -> float | None:
    """``x`` as a JSON-safe float: None where it is None, infinite or NaN."""
    if x is None:
        return None
    x = float(x)
    return x if math.isfinite(x) else None
