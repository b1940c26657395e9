"""The one check behind every contract of the report's files (``metrics.json``, ``fleet.json``): a JSON Schema
(draft 2020-12) and no NaN, as one line naming the file and the key; and jsonschema imported without its optional IRI
grammar (:func:`skip_iri_grammar`).
"""

from __future__ import annotations

import json
import math
import sys
from collections.abc import Mapping
from functools import lru_cache
from pathlib import Path
from typing import Any

from imuchar_helpers.errors import ImucharError


def skip_iri_grammar() -> None:
    """Keep jsonschema from loading ``rfc3987_syntax`` in this process (call it before jsonschema or nbformat is first
    imported; it does nothing after).

    jsonschema imports that package when it is installed (JupyterLab's jupyter-events pulls it in), and the package
    compiles a Lark grammar on import: about 1.5 s in every process that validates JSON, which is twice a chapter (its
    build process, through nbformat, and its kernel, through the metrics schema). Only the ``iri`` and
    ``iri-reference`` format checks use it; no schema here names those formats, and jsonschema checks formats only
    when given a FormatChecker, which nothing here passes. Marked absent, the package is skipped as jsonschema skips
    any optional format package that is not installed.
    """
    if "jsonschema" not in sys.modules:
        sys.modules.setdefault("rfc3987_syntax", None)


@lru_cache(maxsize=4)
def schema_validator(path: str | Path):
    """A draft 2020-12 validator of the JSON Schema at ``path`` (package data), built once."""
    skip_iri_grammar()
    import jsonschema

    return jsonschema.Draft202012Validator(json.loads(Path(path).read_text(encoding="utf-8")))


def check_against(document: Any, validator, *, where: str, fix: str) -> None:
    """Raise one ImucharError line naming the first key of ``document`` that ``validator`` rejects, or its first NaN.

    The one check behind every contract of the report's files (metrics, fleet.json): ``where`` names the file,
    ``fix`` what to do about it.
    """
    skip_iri_grammar()
    import jsonschema

    error = jsonschema.exceptions.best_match(validator.iter_errors(document))
    if error is not None:
        raise ImucharError(f"{where}: at {subscripts(error.absolute_path)}: {error.message}; {fix}")
    bad = non_finite(document)
    if bad is not None:
        raise ImucharError(f"{where}: at {subscripts(bad)}: a NaN or infinite number; write null for a missing value")


def subscripts(path) -> str:
    """``['devices']['imu']['gyro']`` (unambiguous with keys such as "1/8 g_rms"), or "the top level"."""
    return "".join(f"[{p!r}]" for p in path) or "the top level"


def non_finite(value, path=()):
    """The path of the first NaN or infinity in a parsed document, or None."""
    if isinstance(value, float):
        return None if math.isfinite(value) else path
    items = value.items() if isinstance(value, Mapping) else enumerate(value) if isinstance(value, list) else ()
    for key, item in items:
        found = non_finite(item, (*path, key))
        if found is not None:
            return found
    return None
