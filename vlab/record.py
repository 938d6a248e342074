"""Time histories with labels, preallocated for the whole run."""

from __future__ import annotations

import csv
from typing import Iterable

import numpy as np


class Record:
    """A table of named columns, one row per loop step.

    Parameters
    ----------
    columns : iterable of str
        Column names, in the order they are written.
    n_rows : int
        Number of rows to preallocate.
    """

    def __init__(self, columns: Iterable[str], n_rows: int):
        self.columns = list(columns)
        if len(set(self.columns)) != len(self.columns):
            raise ValueError("duplicate column names in a Record")
        self._index = {c: i for i, c in enumerate(self.columns)}
        self.data = np.zeros((n_rows, len(self.columns)))
        self.n = n_rows

    def col(self, name: str) -> int:
        """Index of column ``name`` (look it up once, outside the loop)."""
        return self._index[name]

    def __getitem__(self, name: str) -> np.ndarray:
        return self.data[: self.n, self._index[name]]

    def __contains__(self, name: str) -> bool:
        return name in self._index

    def truncate(self, n_rows: int) -> None:
        """Keep only the first ``n_rows`` rows (a run stopped early)."""
        self.n = min(self.n, n_rows)

    def add(self, name: str, values: np.ndarray) -> None:
        """Append a whole column computed after the run."""
        values = np.asarray(values, float)[: self.n]
        col = np.zeros((self.data.shape[0], 1))
        col[: len(values), 0] = values
        self.data = np.hstack([self.data, col])
        self._index[name] = len(self.columns)
        self.columns.append(name)

    def as_dict(self) -> dict[str, np.ndarray]:
        """``{column: array}`` over the recorded rows."""
        return {c: self.data[: self.n, i] for c, i in self._index.items()}

    def write_csv(self, path, columns: Iterable[str] | None = None) -> None:
        """Write a header row and one row per step (SI units)."""
        cols = list(columns) if columns is not None else self.columns
        idx = [self._index[c] for c in cols]
        with open(path, "w", newline="") as fh:
            w = csv.writer(fh)
            w.writerow(cols)
            block = self.data[: self.n][:, idx]
            fh.writelines(",".join(f"{v:.9g}" for v in row) + "\n" for row in block)


class WritesColumns:
    """Mixin of the loop's partitions and loading systems: ``columns()`` names what the
    object records; :meth:`bind` looks their indices up once, into ``self._cols`` (a list)
    and ``self._record_columns`` (an int array, for kernels), so that the per-step
    ``record(n, row)`` writes by integer index."""

    _record_columns = np.zeros(0, dtype=np.int64)

    def columns(self) -> list[str]:
        """Names of the record columns this object writes."""
        raise NotImplementedError

    def bind(self, record: Record) -> None:
        """Look up the record's column indices once (outside the loop)."""
        self._cols = [record.col(c) for c in self.columns()]
        self._record_columns = np.array(self._cols, dtype=np.int64)
