"""The slow, exact pass over a CSV that pyarrow refused: the first bad line and column, or the one repair
(a truncated last line); and where a data row is in the file (:func:`row_lines`).
"""

from __future__ import annotations

import csv
import io
from pathlib import Path

from imuchar_helpers.io.layout import Layout
from imuchar_helpers.io.reading.source import bytes_fault, open_text, raw_bytes
from imuchar_helpers.io.validation import quoted


def is_number(cell: str) -> bool:
    """Whether ``cell`` reads as a float."""
    try:
        float(cell)
    except ValueError:
        return False
    return True


def diagnose(path: Path, layout: Layout, skipped: int, used: dict[int, str], n_columns: int) -> tuple[str, int | None]:
    """Find the first bad line exactly. Returns (message, line to drop or None)."""
    fault = bytes_fault(path)
    if fault:
        return fault, None
    first_data_line = first_row_line(path, layout, skipped)
    bad: tuple[int, str] | None = None
    last_line = 0
    text = raw_bytes(path).decode("utf-8-sig")
    reader = csv.reader(io.StringIO(text, newline=""), delimiter=layout.delimiter)
    try:
        for row in reader:
            line = reader.line_num
            last_line = line
            if line < first_data_line or not row:
                continue
            if bad is not None:
                return bad[1], None  # a bad line that is not the last one: a real error
            if len(row) < n_columns:
                bad = (line, f"{path} line {line}: {len(row)} columns where the file has {n_columns}; repair or delete "
                             "the line")
                continue
            if len(row) > n_columns:
                return (f"{path} line {line}: {len(row)} columns where the file has {n_columns}; repair or delete the "
                        "line "
                        f"(or check the layout's delimiter {layout.delimiter!r})", None)
            if (
                line == first_data_line
                and not layout.header
                and not any(is_number(c.strip()) for c in row if c.strip())
            ):
                return (
                    f"{path} line {line}: the first row is all names ({', '.join(c.strip() for c in row[:4])}"
                    f"{' ...' if len(row) > 4 else ''}), a header, but the layout {layout.path.name} says header = "
                    "false; "
                    "set header = true",
                    None,
                )
            for index, what in used.items():
                cell = row[index].strip()
                if cell and not is_number(cell):
                    if line == first_data_line:  # no row read yet: perhaps not a recording, so its text is not quoted
                        return (
                            f"{path} line {line}, column {index + 1} ({what}): the first data row is not numbers; "
                            "point the run at the recording, or check the layout's header and column map",
                            None,
                        )
                    return (
                        f"{path} line {line}, column {index + 1} ({what}): {quoted(cell)} is not a number; "
                        "fix the cell or check the layout's column map",
                        None,
                    )
    except csv.Error as exc:
        return f"{path} line {reader.line_num}: is not CSV ({exc}); check the layout's delimiter and quoting", None
    if bad is not None and bad[0] == last_line:
        return bad[1], last_line
    return f"{path}: could not be parsed as CSV with delimiter {layout.delimiter!r}; check the layout", None


def first_row_line(path: Path, layout: Layout, skipped: int) -> int:
    """The physical line number of the first data row (after comments, blank lines and the header)."""
    wanted = skipped + (1 if layout.header else 0)
    with open_text(path) as handle:
        reader = csv.reader(handle, delimiter=layout.delimiter)
        for number, _ in enumerate(reader):
            if number == wanted:
                return reader.line_num
    return wanted + 1


def row_lines(path: Path, first_data_line: int, rows) -> list[int]:
    """Physical line numbers of data rows ``rows`` (0-based), skipping the empty lines the table reader skips."""
    wanted = sorted(set(int(r) for r in rows))
    found: dict[int, int] = {}
    row = -1
    with open_text(path) as handle:
        for number, line in enumerate(handle, start=1):
            if number < first_data_line or not line.strip("\r\n"):
                continue
            row += 1
            if row in wanted:
                found[row] = number
                if len(found) == len(wanted):
                    break
    return [found.get(int(r), first_data_line + int(r)) for r in rows]


def csv_locator(path: Path, first_data_line: int):
    """``locate`` for :mod:`imuchar_helpers.io.validation`: a data row's index as "line N" of the file."""
    return lambda row: f"line {row_lines(path, first_data_line, [row])[0]}"
