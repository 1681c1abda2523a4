"""Export a result store: CSV (stdlib) or Parquet (pyarrow, the optional ``parquet`` extra).

Both stream the rows from an SQLite cursor in batches, so memory stays flat for any store.
"""

from __future__ import annotations

import csv
from pathlib import Path

from ..errors import InputError
from .store import BOOL_COLUMNS, SUMMARY_COLUMNS

BATCH = 2000

_TYPES = {"REAL": "float64", "INTEGER": "int64", "TEXT": "string"}


def require_pyarrow():
    try:
        import pyarrow  # noqa: F401
        import pyarrow.parquet  # noqa: F401
    except ImportError:
        raise InputError(
            "--parquet needs pyarrow, which is not installed: install the 'parquet' extra "
            "(pip install 'esail[parquet]') or export with --csv."
        ) from None


def _columns(solutions: bool) -> list[str]:
    return SUMMARY_COLUMNS + (["solution_json"] if solutions else [])


def to_csv(store, path: str | Path, *, solutions: bool = False) -> int:
    """Write every row to ``path`` (via a temporary file and a rename), or to standard output
    when ``path`` is ``"-"``. Booleans are written 0/1, as stored. Returns the row count."""
    import os
    import sys
    import tempfile

    from ..solution import default_file_mode

    cols = _columns(solutions)
    if str(path) == "-":
        return _write_csv(store, sys.stdout, cols, solutions)
    path = Path(path)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", dir=str(path.resolve().parent))
    try:
        with os.fdopen(fd, "w", newline="") as fh:
            n = _write_csv(store, fh, cols, solutions)
        os.chmod(tmp, default_file_mode())  # mkstemp's 0600 would hide the export from the group
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise
    return n


def _write_csv(store, fh, cols: list[str], solutions: bool) -> int:
    w = csv.writer(fh, lineterminator="\n")
    w.writerow(cols)
    n = 0
    for row in store.rows(solutions=solutions):
        w.writerow(["" if row[c] is None else (int(row[c]) if isinstance(row[c], bool) else row[c])
                    for c in cols])
        n += 1
    return n


def to_parquet(store, path: str | Path, *, solutions: bool = False) -> int:
    """Write every row to a Parquet file in batches of ``BATCH`` rows. Returns the row count."""
    require_pyarrow()
    import os

    import pyarrow as pa
    import pyarrow.parquet as pq

    from .store import COLUMNS

    path = Path(path)
    cols = _columns(solutions)
    kinds = dict(COLUMNS)
    schema = pa.schema([(c, pa.bool_() if c in BOOL_COLUMNS else getattr(pa, _TYPES[kinds[c].split()[0]])())
                        for c in cols])
    tmp = path.with_name(f".{path.name}.tmp")
    n = 0
    try:
        with pq.ParquetWriter(str(tmp), schema) as writer:
            batch = []
            for row in store.rows(solutions=solutions):
                batch.append(row)
                if len(batch) >= BATCH:
                    writer.write_table(pa.Table.from_pylist(batch, schema=schema))
                    n += len(batch)
                    batch = []
            if batch or n == 0:
                writer.write_table(pa.Table.from_pylist(batch, schema=schema))
                n += len(batch)
        os.replace(tmp, path)
    except BaseException:
        if tmp.exists():
            tmp.unlink()
        raise
    return n
