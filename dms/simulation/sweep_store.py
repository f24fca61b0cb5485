"""Where a sweep keeps its runs: an append-only journal, and the one results table made from it.

``OUT/runs.jsonl`` gets one line per finished run the moment it finishes: the run's key and its
results, written with a single ``write`` on a file opened ``O_APPEND``, so a line is whole or (if
the process is killed in the middle of it) torn at the end of the file, where reading skips it.
A run whose key is in the journal is never run again: the key hashes the run's resolved tables and
seed (:func:`dms.simulation.sweep_tables.run_key`), so the same directory serves several specs and a
changed spec reruns only what changed. Each run's row is a pure function of its key's inputs, so
the table is the same whether the runs finished in one go or over several interrupted ones.

``OUT/results.parquet`` (or ``results.csv`` with ``--format csv``) is the table of the spec's runs
in the spec's order, rewritten whole (to a temporary file, then renamed over the old one) after
every sweep. Parquet needs pyarrow (the ``sweep`` extra); there is no silent fallback to CSV.
"""

from __future__ import annotations

import csv
import json
import math
import os
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any

from dms.simulation.sweep_spec import Run

JOURNAL = "runs.jsonl"


class Journal:
    """The finished runs of a sweep directory, by key; :meth:`append` records one more."""

    def __init__(self, out: Path) -> None:
        self.path = out / JOURNAL
        self.rows: dict[str, dict[str, Any]] = {}
        self.torn = 0
        self.torn_tail = False
        out.mkdir(parents=True, exist_ok=True)
        if self.path.exists():
            self._read()
        self._fd = os.open(self.path, os.O_WRONLY | os.O_APPEND | os.O_CREAT, 0o644)
        if self.torn_tail:
            os.write(self._fd, b"\n")  # the next line starts on a line of its own

    def _read(self) -> None:
        data = self.path.read_bytes()
        self.torn_tail = bool(data) and not data.endswith(b"\n")
        for line in data.split(b"\n"):
            if not line.strip():
                continue
            try:
                row = json.loads(line)
            except ValueError:
                self.torn += 1  # a line cut by a kill: that run is run again
                continue
            if isinstance(row, dict) and isinstance(row.get("key"), str):
                self.rows.setdefault(row["key"], row)

    def append(self, row: Mapping[str, Any]) -> None:
        line = json.dumps(_jsonable(row), separators=(",", ":"), allow_nan=False).encode() + b"\n"
        os.write(self._fd, line)
        self.rows.setdefault(str(row["key"]), json.loads(line))  # as a later read will see it

    def close(self) -> None:
        os.fsync(self._fd)
        os.close(self._fd)


def _jsonable(row: Mapping[str, Any]) -> dict[str, Any]:
    """NaN (a phase with no tick) as null: the journal is strict JSON."""
    return {k: (None if isinstance(v, float) and math.isnan(v) else v) for k, v in row.items()}


def table_rows(
    runs: Sequence[Run], results: Mapping[str, Mapping[str, Any]], axes: Sequence[str]
) -> list[dict[str, Any]]:
    """One row per run that has a result, in the spec's order: what the run was, then what it gave."""
    out = []
    for run in runs:
        res = results.get(run.key)
        if res is None:
            continue
        values = dict(run.setting.values)
        row: dict[str, Any] = {"setting": run.setting.index, "label": run.setting.label, "learner": run.learner,
                               "profile": run.profile, "seed": run.seed}  # fmt: skip
        for axis in axes:
            row[axis] = _cell(values.get(axis))
        row.update(res)
        out.append(row)
    # a journal kept across versions: a column a run of an older version did not record is empty
    columns = list(dict.fromkeys(k for row in out for k in row))
    return [{k: row.get(k) for k in columns} for row in out]


def _cell(value: Any) -> Any:
    """An axis value as a table cell: numbers, strings and booleans as they are, anything else as JSON."""
    if value is None or isinstance(value, bool | int | float | str):
        return float(value) if isinstance(value, int) and not isinstance(value, bool) else value
    return json.dumps(value, sort_keys=True)


def write_table(rows: Iterable[Mapping[str, Any]], out: Path, fmt: str) -> Path:
    """Write the results table atomically; returns its path."""
    rows = list(rows)
    path = out / f"results.{fmt}"
    tmp = out / f".results.{fmt}.tmp"
    if fmt == "parquet":
        import pyarrow as pa
        import pyarrow.parquet as pq

        pq.write_table(pa.Table.from_pylist(rows), tmp)
    else:
        columns = list(rows[0]) if rows else ["key"]
        with tmp.open("w", encoding="utf-8", newline="") as f:
            writer = csv.DictWriter(f, fieldnames=columns)
            writer.writeheader()
            writer.writerows(rows)
    os.replace(tmp, path)
    return path


def read_table(path: Path) -> list[dict[str, Any]]:
    """The rows of a results table (Parquet or CSV, by its suffix)."""
    if path.suffix == ".parquet":
        import pyarrow.parquet as pq

        return pq.read_table(path).to_pylist()
    with path.open(encoding="utf-8", newline="") as f:
        return list(csv.DictReader(f))


def check_format(fmt: str) -> None:
    """Refuse ``parquet`` without pyarrow, naming the extra (one line, no fallback)."""
    if fmt == "parquet":
        try:
            import pyarrow.parquet  # noqa: F401
        except ImportError as exc:
            raise ValueError(f"results as Parquet need pyarrow ({exc}): pip install 'mini-hw[sweep]', "
                             "or --format csv") from None  # fmt: skip
