"""The SQLite result store (stdlib ``sqlite3``): one row per case, keyed on :meth:`Case.key`.

Why it survives being killed: the store is in WAL mode and only the parent process writes,
one transaction per finished case. SQLite's write-ahead log makes each committed row durable
against a crash of the writing process (SIGINT or SIGKILL); a killed run loses only the cases
that were still being solved, and re-running the same command resumes (done cases are
skipped). ``synchronous=NORMAL`` gives up durability of the last commits against a power
cut, never consistency.

Schema (``schema_version`` in table ``meta``, see docs/sweeps.md): table ``results`` with
summary columns in user units (dates TDB, days, mm/s^2, km, m/s, seconds) and the full
solution JSON (:meth:`esail.Solution.to_json`, NULL for a case that raised).
"""

from __future__ import annotations

import datetime as _dt
import sqlite3
from pathlib import Path

from .. import __version__
from ..errors import InputError

SCHEMA_VERSION = 1

STATUSES = ("verified", "unverified", "not_converged", "error")
"""verified: converged and passed verification; unverified: converged, failed verification;
not_converged: the solver stopped without converging; error: the case raised."""

COLUMNS = [
    ("case_key", "TEXT PRIMARY KEY"),
    ("kind", "TEXT"),
    ("departure", "TEXT"),
    ("target", "TEXT"),
    ("depart_tdb", "TEXT"),          # the case's (grid) departure epoch
    ("depart_et", "REAL"),           # TDB s past J2000
    ("ac_mm_s2", "REAL"),
    ("method", "TEXT"),
    ("sail", "TEXT"),
    ("free_from_tdb", "TEXT"),       # departure free inside [free_from, free_to], else NULL
    ("free_to_tdb", "TEXT"),
    ("status", "TEXT"),
    ("converged", "INTEGER"),
    ("verified", "INTEGER"),
    ("tf_days", "REAL"),
    ("departure_tdb", "TEXT"),       # the solution's departure (optimised when free)
    ("arrival_tdb", "TEXT"),
    ("position_miss_km", "REAL"),
    ("velocity_miss_m_s", "REAL"),
    ("iterations", "INTEGER"),
    ("solve_time_s", "REAL"),        # IPOPT time of the kept solve
    ("wall_time_s", "REAL"),         # the whole case on its worker
    ("warm_start", "TEXT"),          # cold | previous (continuation) | previous+cold
    ("error", "TEXT"),
    ("attempts", "INTEGER"),
    ("worker", "TEXT"),
    ("finished_utc", "TEXT"),
    ("solution_json", "TEXT"),
]
SUMMARY_COLUMNS = [c for c, _ in COLUMNS if c != "solution_json"]


class StoreError(InputError):
    """The store cannot be used: missing directory, not an esail store, another schema version."""


class Store:
    """A result store at ``path`` (``":memory:"`` for a throw-away one).

    ``create``: make the file if it does not exist (its directory must exist); with
    ``create=False`` a missing file is an error (export, summary).
    """

    def __init__(self, path: str | Path, *, create: bool = True, name: str = "--store"):
        self.path = str(path)
        self.name = name
        self.db = None
        check_path(self.path, create=create, name=name)
        try:
            self.db = sqlite3.connect(self.path, isolation_level=None, timeout=30.0)
            self.db.row_factory = sqlite3.Row
            self._init()
        except sqlite3.DatabaseError as exc:
            self.close()
            raise StoreError(f"{name} {self.path}: not an esail result store ({exc}).") from None

    def _init(self):
        db = self.db
        tables = {r[0] for r in db.execute("SELECT name FROM sqlite_master WHERE type='table'")}
        if not tables:
            db.execute("PRAGMA journal_mode=WAL")
            db.execute("BEGIN IMMEDIATE")
            db.execute("CREATE TABLE meta (key TEXT PRIMARY KEY, value TEXT)")
            db.execute(f"CREATE TABLE results ({', '.join(f'{c} {t}' for c, t in COLUMNS)})")
            db.execute("CREATE INDEX results_target ON results (target, ac_mm_s2, status)")
            now = _utc_now()
            db.executemany("INSERT INTO meta VALUES (?, ?)", [
                ("schema_version", str(SCHEMA_VERSION)), ("created_by", f"esail {__version__}"),
                ("created_utc", now)])
            db.execute("COMMIT")
        elif "meta" not in tables or "results" not in tables:
            raise StoreError(f"{self.name} {self.path}: an SQLite file but not an esail result store "
                             f"(tables {sorted(tables)}); choose another path.")
        else:
            row = db.execute("SELECT value FROM meta WHERE key='schema_version'").fetchone()
            version = None if row is None else row[0]
            if version != str(SCHEMA_VERSION):
                made = db.execute("SELECT value FROM meta WHERE key='created_by'").fetchone()
                raise StoreError(
                    f"{self.name} {self.path}: store schema version {version}"
                    f"{' (written by ' + made[0] + ')' if made else ''}, but esail {__version__} "
                    f"reads version {SCHEMA_VERSION}; open it with the esail version that wrote it "
                    "(e.g. to export it), or start a new store."
                )
            db.execute("PRAGMA journal_mode=WAL")
        db.execute("PRAGMA synchronous=NORMAL")

    # -------------------------------------------------------------- writing (parent only)
    def record(self, result: dict, *, keep_better: bool = False) -> bool:
        """Insert or replace one case's result in one transaction; ``attempts`` counts runs.

        ``keep_better``: a verified row is only replaced by a verified, shorter flight.
        Returns whether the row was written.
        """
        if keep_better:
            old = self.db.execute("SELECT status, tf_days FROM results WHERE case_key=?",
                                  (result["case_key"],)).fetchone()
            if old is not None and old[0] == "verified" and not (
                    result.get("status") == "verified" and result["tf_days"] < old[1]):
                self.db.execute("UPDATE results SET attempts=attempts + 1 WHERE case_key=?", (result["case_key"],))
                return False
        row = {c: result.get(c) for c, _ in COLUMNS}
        row["finished_utc"] = row["finished_utc"] or _utc_now()
        names = [c for c, _ in COLUMNS if c != "attempts"]
        sets = ", ".join(f"{c}=excluded.{c}" for c in names if c != "case_key")
        sql = (f"INSERT INTO results ({', '.join(names)}, attempts) "
               f"VALUES ({', '.join('?' * len(names))}, 1) "
               f"ON CONFLICT(case_key) DO UPDATE SET {sets}, attempts=results.attempts + 1")
        self.db.execute(sql, [row[c] for c in names])  # autocommit: one transaction
        return True

    # -------------------------------------------------------------- reading
    def status(self, key: str) -> str | None:
        row = self.db.execute("SELECT status FROM results WHERE case_key=?", (key,)).fetchone()
        return None if row is None else row[0]

    def solution_json(self, key: str) -> str | None:
        row = self.db.execute("SELECT solution_json FROM results WHERE case_key=?", (key,)).fetchone()
        return None if row is None else row[0]

    def row(self, key: str) -> dict | None:
        cur = self.db.execute(f"SELECT {', '.join(SUMMARY_COLUMNS)} FROM results WHERE case_key=?", (key,))
        r = cur.fetchone()
        return None if r is None else dict(r)

    def rows(self, where: str = "", params=(), *, solutions: bool = False, order: str = "departure, target, ac_mm_s2, method, depart_et, case_key"):
        """Iterate rows as dicts (a cursor: memory stays flat for any store size)."""
        cols = SUMMARY_COLUMNS + (["solution_json"] if solutions else [])
        sql = f"SELECT {', '.join(cols)} FROM results {('WHERE ' + where) if where else ''} ORDER BY {order}"
        for r in self.db.execute(sql, params):
            yield dict(r)

    def counts(self) -> dict:
        out = {s: 0 for s in STATUSES}
        for status, n in self.db.execute("SELECT status, COUNT(*) FROM results GROUP BY status"):
            out[status] = n
        out["total"] = sum(out[s] for s in STATUSES)
        return out

    def best_per_target(self) -> list[dict]:
        """Per (departure, target, a_c, method): the verified case with the shortest flight."""
        sql = """
            SELECT g.departure, g.target, g.ac_mm_s2, g.method, r.departure_tdb, r.tf_days,
                   r.arrival_tdb, r.position_miss_km, r.velocity_miss_m_s, g.cases, g.verified,
                   g.first_tdb, g.last_tdb
            FROM (SELECT departure, target, ac_mm_s2, method, COUNT(*) AS cases,
                         SUM(status='verified') AS verified,
                         MIN(depart_tdb) AS first_tdb, MAX(depart_tdb) AS last_tdb,
                         MIN(CASE WHEN status='verified' THEN tf_days END) AS best
                  FROM results GROUP BY departure, target, ac_mm_s2, method) g
            LEFT JOIN results r
              ON r.departure=g.departure AND r.target=g.target AND r.ac_mm_s2=g.ac_mm_s2
             AND r.method=g.method AND r.status='verified' AND r.tf_days=g.best
            GROUP BY g.departure, g.target, g.ac_mm_s2, g.method
            ORDER BY g.target, g.ac_mm_s2, g.method"""
        out = []
        for r in self.db.execute(sql):
            out.append(dict(r))
        return out

    def meta(self) -> dict:
        return {k: v for k, v in self.db.execute("SELECT key, value FROM meta")}

    def close(self):
        db = getattr(self, "db", None)
        if db is not None:
            db.close()
            self.db = None

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


def check_path(path: str, *, create: bool = True, name: str = "--store") -> None:
    """Raise :class:`StoreError` if ``path`` cannot hold a store (checked before anything runs)."""
    if str(path) == ":memory:":
        return
    p = Path(path)
    if p.is_dir():
        raise StoreError(f"{name} {path}: is a directory; give a file path such as {p / 'results.sqlite'}.")
    if not p.exists():
        if not create:
            raise StoreError(f"{name} {path}: no such store.")
        if not p.resolve().parent.is_dir():
            raise StoreError(
                f"{name} {path}: the directory {p.resolve().parent} does not exist; "
                "create it first or choose another path."
            )


def _utc_now() -> str:
    return _dt.datetime.now(_dt.timezone.utc).strftime("%Y-%m-%dT%H:%M:%SZ")
