"""A run's timeseries, written as the loop produces it and read back one column at a time.

The metrics logger derives its rows in batches during the run (:meth:`sims.metrics.MetricsLogger.flush`) and
hands them to a :class:`TimeseriesStore`: it appends them to ``timeseries.csv`` and to one binary file per column
in a scratch folder beside it. The analysis after the loop (steps, summary, plots, slip report) reads the columns
it needs from those files, one or a few at a time, so a run's memory does not grow with its length: a 160-step
walk holds no more rows in memory than a 10-step one.

Numbers are stored as float64 (an empty cell as NaN); a text column (``phase``) as the index of its value in
its list of names. :class:`CsvColumns` reads the same columns from a finished run's ``timeseries.csv`` (the
``slip-report`` command on a run folder).
"""

from __future__ import annotations

import csv
import math
import shutil
import tempfile
from pathlib import Path

import numpy as np

from sims.outputs import csv_cell

_NUMBER_TYPES = {float, int, np.float64, np.int64, np.int32}
"""Cells written as %.9g in one pass (csv_cell formats a float so and writes an int's str; a float32's str differs)."""
_INT_TYPES = {int, np.int64, np.int32}
SCRATCH_PREFIX = ".columns-"
"""Prefix of the scratch folder of the binary columns (removed by :meth:`TimeseriesStore.discard`)."""


class TimeseriesStore:
    """``timeseries.csv`` at ``csv_path`` with ``columns``, written by :meth:`append`; columns read by :meth:`column`.

    Args:
        csv_path: Where the CSV goes (its folder must exist; the scratch folder is made beside it).
        columns: The column names, in row order.
        text_columns: ``name -> tuple of the values it takes``, for the columns that hold text.
    """

    def __init__(self, csv_path: Path, columns, text_columns: dict):
        self.columns = list(columns)
        self._index = {c: i for i, c in enumerate(self.columns)}
        self._text = {self._index[name]: {v: k for k, v in enumerate(values)} for name, values in text_columns.items()}
        self._names = {self._index[name]: tuple(values) for name, values in text_columns.items()}
        self._folder = Path(tempfile.mkdtemp(dir=Path(csv_path).parent, prefix=SCRATCH_PREFIX))
        self._csv = open(csv_path, "w", newline="")
        self._writer = csv.writer(self._csv)
        self._writer.writerow(self.columns)
        self._files = [open(self._folder / f"{i}.f64", "wb") for i in range(len(self.columns))]
        self._length = 0  # rows appended so far
        # one line's format: %.9g for a number (csv_cell's), %s for a text column's value; "nan" cells then empty
        cells = ["%s" if j in self._text else "%.9g" for j in range(len(self.columns))]
        self._template = ",".join(cells) + "\r\n"  # the csv writer's line end
        names = [v for values in self._names.values() for v in values]
        self._quoted = any(v in ("", "nan") or any(c in v for c in ',"\r\n') for v in names)
        """Whether a text value would be quoted or emptied (then every row goes through the csv writer)."""

    def __len__(self) -> int:
        return self._length

    def _number(self, j: int, value) -> float:
        if j in self._text:
            return float(self._text[j][value])
        return math.nan if value == "" or value is None else float(value)

    def append(self, rows) -> None:
        """Append rows (lists in column order) to the CSV and to every column's file."""
        if not rows:
            return
        data = self._numbers(rows)
        if data is not None:  # numbers, empty cells and the text columns' values: the whole batch at once
            self._csv.write(self._csv_text(data))
        else:
            writer, number = self._writer, self._number
            for row in rows:
                writer.writerow([csv_cell(v) for v in row])
            data = np.array([[number(j, v) for j, v in enumerate(row)] for row in rows], dtype=np.float64)
        for j, handle in enumerate(self._files):
            np.ascontiguousarray(data[:, j]).tofile(handle)
        self._length += len(rows)

    def _numbers(self, rows):
        """The rows as float64 (n, columns), converted by column; None if a cell is something else.

        Accepted: numbers below 1e9 in magnitude (where %.9g and an int's str agree), empty cells, and a text
        column's values.
        """
        cells = np.array(rows, dtype=object)
        if cells.ndim != 2 or cells.shape[1] != len(self.columns) or self._quoted:
            return None
        data = np.empty(cells.shape)
        for j in range(cells.shape[1]):
            column = cells[:, j]
            if j in self._text:
                lookup = self._text[j]
                if not all(isinstance(v, str) and v in lookup for v in column):
                    return None
                data[:, j] = [lookup[v] for v in column]
                continue
            kinds = set(map(type, column))
            if not all(k in _NUMBER_TYPES or k is str or k is type(None) for k in kinds):
                return None
            if str in kinds or type(None) in kinds:
                empty = np.fromiter((v is None or v == "" for v in column), bool, len(column))
                if any(isinstance(v, str) for v in column[~empty]):  # text csv_cell writes as it is
                    return None
                values = np.full(len(column), math.nan)
                values[~empty] = column[~empty].astype(np.float64)
            else:
                values = column.astype(np.float64)
            if any(k in _INT_TYPES for k in kinds) and np.any(np.abs(values[np.isfinite(values)]) >= 1e9):
                return None
            data[:, j] = values
        return data

    def _csv_text(self, data) -> str:
        """The CSV lines of ``data`` as :func:`sims.outputs.csv_cell` and the csv writer write them."""
        lines = data.tolist()
        for j, names in self._names.items():
            for line in lines:
                line[j] = names[int(line[j])]
        template = self._template
        text = "\n" + "".join([template % tuple(line) for line in lines])
        nan_cells = ((",nan,", ",,"), (",nan,", ",,"), (",nan\r", ",\r"), ("\nnan,", "\n,"), ("\nnan\r", "\n\r"))
        for cell, empty in nan_cells:  # ",nan," twice: in ",nan,nan," neighbours share a comma
            text = text.replace(cell, empty)
        return text[1:]

    def close(self) -> None:
        """Finish the CSV and the column files (the columns stay readable until :meth:`discard`)."""
        if not self._csv.closed:
            self._csv.close()
            for handle in self._files:
                handle.close()

    def column(self, name: str) -> np.ndarray:
        """A numeric column (NaN for empty cells), or a text column's value indices; :meth:`close` first."""
        if not self._csv.closed:
            for handle in self._files:
                handle.flush()
        return np.fromfile(self._folder / f"{self._index[name]}.f64", dtype=np.float64)

    def text_column(self, name: str) -> np.ndarray:
        """A text column's values."""
        names = np.array(self._names[self._index[name]])
        return names[self.column(name).astype(np.intp)]

    def discard(self) -> None:
        """Close the files and remove the scratch folder of the binary columns (the CSV stays)."""
        self.close()
        shutil.rmtree(self._folder, ignore_errors=True)


class CsvColumns:
    """Columns of a finished ``timeseries.csv``, each read in one pass over the file (only its values kept)."""

    def __init__(self, path: Path):
        self.path = Path(path)
        with open(self.path, newline="") as handle:
            self.columns = next(csv.reader(handle), [])
        self._index = {c: i for i, c in enumerate(self.columns)}

    def _cells(self, name: str):
        j = self._index.get(name)
        with open(self.path, newline="") as handle:
            reader = csv.reader(handle)
            next(reader, None)
            for row in reader:
                yield row[j] if j is not None and j < len(row) else ""

    def column(self, name: str) -> np.ndarray:
        """A numeric column (NaN for empty cells and for a column the file does not have)."""

        def number(text):
            try:
                return float(text)
            except ValueError:
                return math.nan

        return np.fromiter((number(c) for c in self._cells(name)), dtype=np.float64)

    def text_column(self, name: str) -> np.ndarray:
        """A text column's values."""
        return np.array(list(self._cells(name)))
