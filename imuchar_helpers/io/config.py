"""Reading the project's TOML files (layouts, manifests, datasheets) strictly.

Every unknown key is an error that names the file, the table, the key and the
closest valid key, so a typo never silently drops a setting.
"""

from __future__ import annotations

import difflib
import math
import tomllib
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

from imuchar_helpers.errors import ImucharError
from imuchar_helpers.io.validation import regular_file
from imuchar_helpers.units import STILLNESS_DEFAULTS


def load_toml(path: str | Path, what: str) -> dict[str, Any]:
    """Parse the TOML file ``path`` (a ``what``, e.g. "layout"), or raise one clear line."""
    path = regular_file(path, None, fix=f"point it at the {what}'s .toml file",
                        missing=f"{what} file not found; check the path (relative paths are taken from the manifest's "
                                "folder)")
    try:
        with path.open("rb") as handle:
            return tomllib.load(handle)
    except tomllib.TOMLDecodeError as exc:
        raise ImucharError(f"{path}: not valid TOML ({exc}); fix the {what} file's syntax") from None
    except UnicodeDecodeError:
        raise ImucharError(f"{path}: not a UTF-8 text file; save the {what} as UTF-8 TOML") from None
    except OSError as exc:
        raise ImucharError(f"{path}: the {what} file cannot be read ({exc.strerror}); check the file") from None


def suggest(word: str, options, *, otherwise: str, cutoff: float = 0.5) -> str:
    """"did you mean 'x'?" for the closest of ``options`` to ``word``, else ``otherwise``."""
    close = difflib.get_close_matches(str(word), list(options), n=1, cutoff=cutoff)
    return f"did you mean '{close[0]}'?" if close else otherwise


def check_keys(table: Mapping[str, Any], allowed: Iterable[str], *, source: str | Path, where: str) -> None:
    """Raise if ``table`` holds a key outside ``allowed``, suggesting the closest valid one."""
    allowed = list(allowed)
    for key in table:
        if key not in allowed:
            hint = suggest(key, allowed, otherwise=f"valid keys are {', '.join(allowed)}")
            raise ImucharError(f"{source}: unknown key '{key}' in {where}; {hint}")


def require(table: Mapping[str, Any], key: str, kind: type | tuple[type, ...], *, source: str | Path,
            where: str) -> Any:
    """Return ``table[key]``, raising a clear line when it is missing or of the wrong type."""
    if key not in table:
        raise ImucharError(f"{source}: {where} needs the key '{key}'; add it")
    value = table[key]
    if not isinstance(value, kind) or (isinstance(value, bool) and bool not in _as_tuple(kind)):
        names = "/".join(t.__name__ for t in _as_tuple(kind))
        raise ImucharError(f"{source}: '{key}' in {where} must be a {names}, not {value!r}")
    return value


def _as_tuple(kind: type | tuple[type, ...]) -> tuple[type, ...]:
    return kind if isinstance(kind, tuple) else (kind,)


def stillness_table(table, *, source: str | Path, where: str) -> dict[str, float]:
    """The still detector's threshold overrides (a manifest's ``stillness`` or a layout's ``[stillness]``), checked."""
    if not isinstance(table, dict):
        raise ImucharError(f"{source}: {where} must be a table such as {{ gyro_spread_deg_s = 1.0 }}, not {table!r}")
    check_keys(table, STILLNESS_DEFAULTS, source=source, where=where)
    for key, value in table.items():
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value) or value <= 0:
            raise ImucharError(f"{source}: {key} = {value!r} in {where} must be a positive number "
                               f"(the default is {STILLNESS_DEFAULTS[key]:g})")
    return {key: float(value) for key, value in table.items()}


def toml_string(text: str) -> str:
    """``text`` as a TOML basic string: quotes, backslashes and every control character escaped.

    A file or column name holding a newline, a quote or a DEL stays one value on one line (it cannot
    add a key). A name that is not valid Unicode text (undecodable bytes in a file name) is an error.
    """
    text = str(text)
    try:
        text.encode("utf-8")
    except UnicodeEncodeError:
        raise ImucharError(f"{text!r}: the name holds bytes that are not UTF-8 text; rename it") from None
    out = []
    for ch in text:
        if ch in '"\\':
            out.append("\\" + ch)
        elif ord(ch) < 0x20 or ord(ch) == 0x7F or 0x80 <= ord(ch) < 0xA0 or ch in "\u2028\u2029":
            out.append(f"\\u{ord(ch):04X}")
        else:
            out.append(ch)
    return '"' + "".join(out) + '"'


def comment_text(text: str) -> str:
    """``text`` for a ``#`` comment: one line, control characters shown escaped (a name cannot end the comment)."""
    return toml_string(text)[1:-1]
