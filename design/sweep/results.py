"""The result rows of a sweep: one Parquet file per case under ``DIR/results/``.

A row is written as ``DIR/results/<case_key>.parquet`` through a temporary file and a rename
(:func:`seatbase.files.atomic_write_bytes`): a crash leaves complete rows only (a temporary file
starts with "." and is not part of the dataset), and writing a case again replaces its one file,
so a case can never have two rows. ``pandas.read_parquet(DIR / "results")`` reads them all.

Columns: ``case_key``, ``controller``, the factor columns, ``error`` (empty unless the case
failed), ``wall_s`` (the task's wall time, s), ``version`` (of the package that ran it), then
the metrics. Numbers are float64 (``seed`` int64), text is string. The dataset takes its schema
from one file, so every file must carry every column: a row is written with all the columns
seen so far, and :meth:`ResultsWriter.finish` rewrites the few earlier rows that lack a column
seen later (new metric columns appear with the first successful row, and with a ``tone_hz``
factor each tone brings its own ``attenuation_db.<sensor>.<frequency>`` columns).
"""

from __future__ import annotations

from pathlib import Path

import pyarrow as pa
import pyarrow.parquet as pq

from seatbase.files import atomic_write_bytes


def results_dir(out: str | Path) -> Path:
    """The Parquet dataset folder of a sweep folder."""
    return Path(out) / "results"


def existing_keys(out: str | Path) -> set[str]:
    """Keys of the cases that already have a row."""
    folder = results_dir(out)
    if not folder.is_dir():
        return set()
    return {p.stem for p in folder.glob("*.parquet") if not p.name.startswith(".")}


def _type_of(value) -> pa.DataType:
    return pa.string() if isinstance(value, str) else pa.float64()


class ResultsWriter:
    """Writes rows of one sweep; ``factor_types`` gives each factor column's type ("int",
    "float" or "string")."""

    def __init__(self, out: str | Path, factor_types: dict[str, str]):
        self.folder = results_dir(out)
        kinds = {"int": pa.int64(), "float": pa.float64(), "string": pa.string()}
        fields = [pa.field("case_key", pa.string()), pa.field("controller", pa.string())]
        fields += [pa.field(name, kinds[t]) for name, t in factor_types.items()]
        fields += [pa.field("error", pa.string()), pa.field("wall_s", pa.float64()),
                   pa.field("version", pa.string())]
        self.schema = pa.schema(fields)
        for path in self._files():
            self._grow(pq.read_schema(path))

    def _files(self) -> list[Path]:
        if not self.folder.is_dir():
            return []
        return sorted(p for p in self.folder.glob("*.parquet") if not p.name.startswith("."))

    def _grow(self, schema: pa.Schema) -> None:
        for field in schema:
            if self.schema.get_field_index(field.name) < 0:
                self.schema = self.schema.append(field)

    def write(self, row: dict) -> Path:
        """Write one row (a dict with ``case_key``); returns its file."""
        for name, value in row.items():
            if self.schema.get_field_index(name) < 0:
                self.schema = self.schema.append(pa.field(name, _type_of(value)))
        return self._write_table(row["case_key"], pa.Table.from_pylist([row], schema=self.schema))

    def _write_table(self, key: str, table: pa.Table) -> Path:
        sink = pa.BufferOutputStream()
        pq.write_table(table, sink)
        return atomic_write_bytes(self.folder / f"{key}.parquet", sink.getvalue().to_pybytes())

    def finish(self) -> int:
        """Give every row file the full set of columns; returns how many were rewritten."""
        rewritten = 0
        for path in self._files():
            if pq.read_schema(path).remove_metadata().equals(self.schema):
                continue
            table = pq.read_table(path)
            rows = table.to_pylist()
            self._write_table(path.stem, pa.Table.from_pylist(rows, schema=self.schema))
            rewritten += 1
        return rewritten
