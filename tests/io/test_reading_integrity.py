"""The sha256 a run carries is of the bytes it parsed; a file that changes while it is read is an error."""

from __future__ import annotations

import gzip
import hashlib

import pytest

from imuchar_helpers.errors import ImucharError
from imuchar_helpers.io import reading
from imuchar_helpers.io.layout import load_layout
from imuchar_helpers.io.reading import read_run

from conftest import write_simple_csv


@pytest.mark.parametrize("compress", [False, True], ids=["csv", "gzip"])
def test_the_digest_is_of_the_files_bytes(tmp_path, simple_layout, compress):
    csv = tmp_path / "run.csv"
    write_simple_csv(csv, n=300)
    if compress:
        packed = tmp_path / "run.csv.gz"
        packed.write_bytes(gzip.compress(csv.read_bytes()))
        csv = packed
    run = read_run(csv, load_layout(simple_layout))
    assert run.sha256 == hashlib.sha256(csv.read_bytes()).hexdigest()


def test_a_file_that_changes_while_it_is_read_is_an_error(tmp_path, simple_layout, monkeypatch):
    csv = tmp_path / "run.csv"
    write_simple_csv(csv, n=300)
    real = reading.run.read_table

    def read_then_append(path, *args):
        result = real(path, *args)
        with open(path, "a") as handle:  # the logger is still writing
            handle.write("15500.0,0.001,0.001,0.001,0.01,0.01,1.0\n")
        return result

    monkeypatch.setattr(reading.run, "read_table", read_then_append)
    with pytest.raises(ImucharError, match=r"run\.csv: the file changed while it was being read"):
        read_run(csv, load_layout(simple_layout))


def test_the_truncated_line_repair_still_hashes_the_file(tmp_path, simple_layout):
    csv = tmp_path / "cut.csv"
    write_simple_csv(csv, n=30)
    csv.write_text(csv.read_text() + "2000.0,0.001")
    with pytest.warns(Warning):
        run = read_run(csv, load_layout(simple_layout))
    assert run.sha256 == hashlib.sha256(csv.read_bytes()).hexdigest()
