"""Reading a run's CSV through its layout into one tidy structure (:class:`RunData`, which every reader returns).

The fast path is pyarrow's multithreaded CSV reader. When it refuses a file, a
slow, exact pass over the text finds the first offending line and column so the
error can say where and what to fix. Input files are only ever opened for reading.

Decisions on imperfect files (tested in ``tests/io/test_reading.py``):

* errors: a missing or empty file, a folder, FIFO or device named as the CSV, a symbolic
  link loop, gzip data named ``.csv``, a truncated or corrupt ``.gz``, UTF-16 or Latin-1
  text, NUL bytes (a power cut), a header without data rows, a header row of numbers
  with ``header = true``, a missing column, a column mapped twice, a non-numeric cell,
  empty cells, NaN or inf in a used column, a value that overflows or is beyond any
  sensor after unit scaling, time that goes backwards (a wrapping counter is named),
  a file that changes while it is read, and every error of
  :mod:`imuchar_helpers.io.validation`, which every reader shares (a time unit that
  gives no IMU's rate, naming the likely unit; jumps that move the rate; a rate that
  changes; a rate override more than 10 % from the time column);
* repaired or flagged with a warning: a truncated last line (dropped), repeated
  timestamps (kept and counted by the timing diagnostics), a rate override 1-10 % from
  the time column, a jump that leaves the rate within 10 %;
* simply work: a UTF-8 byte-order mark and Windows line endings.

The sha256 in :attr:`RunData.sha256` is of the bytes the table was parsed from.

The package's parts: :mod:`~imuchar_helpers.io.reading.run_data` (the record and its rate),
:mod:`~imuchar_helpers.io.reading.source` (the file before parsing: its kind, text and gzip data),
:mod:`~imuchar_helpers.io.reading.table` (the preamble, the column map, pyarrow's pass),
:mod:`~imuchar_helpers.io.reading.diagnosis` (the exact pass on a refused file, line numbers),
:mod:`~imuchar_helpers.io.reading.checks` (a column's checks) and :mod:`~imuchar_helpers.io.reading.run`
(:func:`read_run`).
"""

from imuchar_helpers.io.reading.diagnosis import csv_locator
from imuchar_helpers.io.reading.run import read_run
from imuchar_helpers.io.reading.run_data import RATE_OVERRIDE, RunData, sample_rate
from imuchar_helpers.io.reading.source import check_source

__all__ = ["RATE_OVERRIDE", "RunData", "check_source", "csv_locator", "read_run", "sample_rate"]
