"""The one numeric text-table parser of the data reader and the record readers."""

from __future__ import annotations

import numpy as np
import pytest

from sysid import fileio, tables
from sysid.exceptions import DataFormatError
from sysid.tables import RECORD_DIALECT, Dialect, read_numeric_table, read_rows
from sysid.waves import readers


def test_both_readers_use_the_one_parser():
    """The data reader's table and the record readers' rows come from sysid.tables."""
    assert fileio.read_numeric_table is tables.read_numeric_table
    assert readers.read_rows is tables.read_rows and readers.read_lines is tables.read_lines


@pytest.mark.parametrize(
    ("dialect", "line", "fields"),
    [
        (Dialect(), "1, 2,3", ["1", "2", "3"]),
        (Dialect(), "1 \t 2", ["1", "2"]),
        (Dialect(), "1,2,", ["1", "2", ""]),
        (Dialect(";"), " 1; 2 ", ["1", "2"]),
        (RECORD_DIALECT, "1\t\t2", ["1", "", "2"]),
        (RECORD_DIALECT, "1,2,,", ["1", "2"]),
        (RECORD_DIALECT, "1  2", ["1", "2"]),
    ],
)
def test_a_dialect_splits_a_line_into_stripped_fields(dialect, line, fields):
    assert dialect.split(line) == fields


def test_rows_name_the_line_of_what_they_refuse(tmp_path):
    path = tmp_path / "t.txt"
    lines = ["1 2", "", "# note", "3 x", "5 6"]
    with pytest.raises(DataFormatError, match=r"t.txt, line 4: 'x' is not a number"):
        read_rows(path, lines, 0, Dialect(None))
    with pytest.raises(DataFormatError, match=r"line 2: non-finite value 'inf'"):
        read_rows(path, ["1 2", "3 inf"], 0, Dialect(None))
    with pytest.raises(DataFormatError, match=r"line 2: 3 columns where 2 were expected"):
        read_rows(path, ["1 2", "3 4 5"], 0, Dialect(None), uniform=True)


def test_rows_end_at_a_stop_line_and_keep_their_line_numbers(tmp_path):
    lines = ["header", "1 2", "", "3", "End-of-data", "junk"]
    rows = read_rows(tmp_path / "r.txt", lines, 1, RECORD_DIALECT, stop=lambda s: "End" in s)
    assert rows.values == [[1.0, 2.0], [3.0]] and rows.lines == [2, 4]


def test_the_fast_and_the_line_by_line_table_read_the_same_numbers(tmp_path):
    """A ``#`` line in the body sends the table to the line-by-line reader: same result."""
    body = ["0.1,1e-3,-2.5", "0.2,5e-324,3"]
    fast, slow = tmp_path / "fast.csv", tmp_path / "slow.csv"
    fast.write_text("# a comment\ntime,u,y\n" + "\n".join(body) + "\n")
    slow.write_text("# a comment\ntime,u,y\n" + body[0] + "\n# between\n" + body[1] + "\n")
    a, b = read_numeric_table(fast), read_numeric_table(slow)
    assert a[0] == b[0] == ["a comment"] and a[1] == b[1] == ["time", "u", "y"]
    assert a[2].tobytes() == b[2].tobytes() and a[3] == b[3] == 3
    assert a[2].dtype == np.float64 and a[2].shape == (2, 3)
