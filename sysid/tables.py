"""Numeric text tables: the one parser of the data reader and of the record readers.

A table is lines of numbers whose fields are separated by commas, tabs or
white space (a :class:`Dialect` says which), with blank lines and ``#``
comment lines among them, after header lines. Two readers build on it:

* :func:`read_numeric_table` (the table of :func:`sysid.fileio.load`'s CSV
  files): ``#`` comment lines, an optional header row of column names, then
  rows of one width;
* :func:`sysid.waves.readers.read_text` (ground-motion records): free header
  lines, then rows of any width (values may flow across lines) up to a line
  such as ``End-of-data``.

Both read the file with :func:`read_lines`, turn lines into numbers with
:func:`read_rows`, and name the file and line of whatever they refuse, in
the same words.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from sysid.exceptions import DataFormatError

__all__ = [
    "RECORD_DIALECT",
    "Dialect",
    "Rows",
    "is_number",
    "leading_comments",
    "numbers",
    "read_lines",
    "read_numeric_table",
    "read_rows",
]


@dataclass(frozen=True)
class Dialect:
    """How a line of a table splits into fields.

    Attributes
    ----------
    delimiter : str or None
        The field separator; ``None`` sniffs it per line: commas where the line
        has them, else (with ``tabs``) tabs where it has them, else white space.
    tabs : bool
        Sniff tabs before white space (``1\\t\\t2`` then holds an empty field).
    drop_trailing_empty : bool
        Drop a line's trailing empty fields (the last comma of ``1,2,``).
    """

    delimiter: str | None = None
    tabs: bool = False
    drop_trailing_empty: bool = False

    def split(self, line: str) -> list[str]:
        """The fields of ``line``, each stripped of surrounding white space."""
        if self.delimiter is not None:
            fields = [t.strip() for t in line.split(self.delimiter)]
        elif "," in line:
            fields = [t.strip() for t in line.split(",")]
        elif self.tabs and "\t" in line:
            fields = [t.strip() for t in line.split("\t")]
        else:
            fields = line.split()
        if self.drop_trailing_empty:
            while fields and not fields[-1]:
                fields.pop()
        return fields


#: The record readers' dialect: commas, else tabs, else white space; trailing empty fields dropped.
RECORD_DIALECT = Dialect(tabs=True, drop_trailing_empty=True)


@dataclass
class Rows:
    """The numeric rows of a table and the 1-based line number of each."""

    values: list[list[float]] = field(default_factory=list)
    lines: list[int] = field(default_factory=list)


def read_lines(path: Path) -> list[str]:
    """The lines of a UTF-8 text file (a byte-order mark dropped); refused, naming the file,
    when it is not UTF-8."""
    try:
        text = path.read_text(encoding="utf-8-sig")
    except UnicodeDecodeError as exc:
        raise DataFormatError(f"{path}: not a UTF-8 text file ({exc})") from None
    return text.splitlines()


def is_number(token: str) -> bool:
    """Whether ``token`` reads as a float (``nan`` and ``inf`` do)."""
    try:
        float(token)
    except ValueError:
        return False
    return True


def numbers(tokens: Sequence[str]) -> list[float] | None:
    """The floats of ``tokens``; None when there are none or one is not a number."""
    if not tokens:
        return None
    try:
        return [float(t) for t in tokens]
    except ValueError:
        return None


def leading_comments(lines: Sequence[str]) -> tuple[list[str], int]:
    """The ``#`` comment lines before a table's first other line (without the ``#``; blank
    lines skipped), and the index of that line (``len(lines)``: none)."""
    comments: list[str] = []
    i = 0
    while i < len(lines) and (not lines[i].strip() or lines[i].lstrip().startswith("#")):
        if lines[i].strip():
            comments.append(lines[i].strip()[1:].strip())
        i += 1
    return comments, i


def _refused_token(path: Path, lineno: int, tokens: Sequence[str]) -> DataFormatError:
    """The error of a row with a field that is not a number: it names the first one."""
    bad = next(t for t in tokens if not is_number(t))
    return DataFormatError(f"{path}, line {lineno}: {bad!r} is not a number")


def _check_finite(path: Path, lineno: int, tokens: Sequence[str], values: list[float]) -> None:
    """Refuse a row holding ``nan`` or ``inf``, naming the first such field."""
    bad = next((t for t, v in zip(tokens, values, strict=True) if not math.isfinite(v)), None)
    if bad is not None:
        raise DataFormatError(f"{path}, line {lineno}: non-finite value {bad!r}")


def read_rows(
    path: Path,
    lines: Sequence[str],
    start: int,
    dialect: Dialect,
    *,
    columns: int | None = None,
    uniform: bool = False,
    stop: Callable[[str], object] | None = None,
) -> Rows:
    """The numeric rows of ``lines[start:]``; blank and ``#`` lines are skipped.

    Every field must be a finite number, else a :class:`DataFormatError` names
    the file, the line and the field. ``uniform``: every row has ``columns``
    fields (None: as many as the first row), checked before its numbers.
    ``stop``: a line that is not all numbers and for which ``stop(line)`` is
    true ends the table (``End-of-data``) instead of being refused.
    """
    rows = Rows()
    for lineno, raw in enumerate(lines[start:], start=start + 1):
        line = raw.strip()
        if not line or line.startswith("#"):
            continue
        tokens = dialect.split(line)
        if uniform:
            if columns is None:
                columns = len(tokens)
            if len(tokens) != columns:
                raise DataFormatError(
                    f"{path}, line {lineno}: {len(tokens)} columns where {columns} were expected"
                )
        values = numbers(tokens)
        if values is None:
            if stop is not None and stop(line):
                break
            raise _refused_token(path, lineno, tokens)
        _check_finite(path, lineno, tokens, values)
        rows.values.append(values)
        rows.lines.append(lineno)
    return rows


def read_numeric_table(
    path: str | Path, *, delimiter: str | None = ",", header: bool | None = None
) -> tuple[list[str], list[str] | None, np.ndarray, int]:
    """Read a numeric table with ``#`` comment lines and an optional header row.

    Parameters
    ----------
    path : path
        Text file.
    delimiter : str or None
        Column separator; ``None`` splits on commas where a line has them,
        else on whitespace.
    header : bool or None
        Whether the first non-comment line is a header of column names; ``None``
        decides by whether it parses as numbers.

    Returns
    -------
    comments : list of str
        Comment lines without the leading ``#``.
    columns : list of str or None
        Header names, if there was a header.
    table : ndarray, shape (rows, columns)
    first_data_line : int
        1-based line number of the first data row.

    Raises
    ------
    DataFormatError
        Naming the file and the line of a non-numeric token or a row with the
        wrong number of columns.
    """
    path = Path(path)
    lines = read_lines(path)
    fast = _fast_table(lines, delimiter, header)
    if fast is not None:
        return fast
    # the line-by-line reader: slower, but it names the line of any problem
    dialect = Dialect(delimiter)
    comments, i = leading_comments(lines)
    columns: list[str] | None = None
    if i < len(lines):
        tokens = dialect.split(lines[i].strip())
        if header or (header is None and not all(is_number(t) for t in tokens)):
            columns, i = tokens, i + 1
    width = len(columns) if columns is not None else None
    rows = read_rows(path, lines, i, dialect, columns=width, uniform=True)
    if not rows.values:
        raise DataFormatError(
            f"{path}: " + ("a header and no data rows (no samples)" if columns else "no data rows")
        )
    return comments, columns, np.array(rows.values, dtype=np.float64), rows.lines[0]


def _fast_table(
    lines: list[str], delimiter: str | None, header: bool | None
) -> tuple[list[str], list[str] | None, np.ndarray, int] | None:
    """Comments and header parsed by hand, the body by numpy; None if anything is unusual
    (a blank or ``#`` line in the body, a field that is not a finite number, rows of several
    widths): :func:`read_numeric_table` then reads it line by line."""
    comments, i = leading_comments(lines)
    if i >= len(lines):
        return None
    first = lines[i]
    sep = delimiter if delimiter is not None else ("," if "," in first else None)
    tokens = Dialect(sep).split(first) if sep else first.split()
    columns = None
    if header or (header is None and not all(is_number(t) for t in tokens)):
        columns = tokens
        i += 1
    body = lines[i:]
    if not body or any(not ln.strip() or "#" in ln for ln in body):
        return None
    try:
        table = np.loadtxt(body, delimiter=sep, ndmin=2, dtype=np.float64)
    except ValueError:
        return None
    if columns is not None and table.shape[1] != len(columns):
        return None
    if not np.all(np.isfinite(table)):
        return None
    return comments, columns, table, i + 1
