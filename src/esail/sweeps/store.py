"""The SQLite result store (stdlib ``sqlite3``): one row per case, keyed on :meth:`Case.key`.

Why it survives being killed: the store is in WAL mode and only the parent process writes,
one transaction per finished case. SQLite's write-ahead log makes each committed row durable
against a crash of the writing process (SIGINT or SIGKILL); a killed run loses only the cases
that were still being solved, and re-running the same command resumes (done cases are
skipped). ``synchronous=NORMAL`` gives up durability of the last commits against a power
cut, never consistency.

Schema (``schema_version`` in table ``meta``, see docs/sweeps.md): table ``results`` with
summary columns in user units (dates TDB, days, mm/s^2, km, m/s, seconds) and the full
solution JSON (:meth:`esail.Solution.to_json`, NULL for a case that raised); table ``claims``,
the cases runs sharing the store are solving now (:meth:`Store.claim`).

Before anything is written, a file is checked to be an esail store (``PRAGMA application_id``),
of this schema, and undamaged (``PRAGMA quick_check``); a store to be written is then proven
writable by a real write. Anything else is a one-line :class:`StoreError`, and the file is
left as it was.
"""

from __future__ import annotations

import datetime as _dt
import os
import sqlite3
import time
from pathlib import Path

from .._version import __version__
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
BOOL_COLUMNS = ("converged", "verified")
"""Stored as SQLite's 0/1, read back as Python booleans (so JSON output says true/false)."""


APPLICATION_ID = 0x45534C31
"""``PRAGMA application_id`` of an esail store ("ESL1"): what tells our stores from any other
SQLite file before anything is written to it. Stores made before the marker existed carry 0 and
a ``created_by`` row "esail ..." in ``meta``; they are accepted and marked on their first write."""

TABLES = {"meta": ["key", "value"], "results": [c for c, _ in COLUMNS],
          "claims": ["case_key", "owner", "expires_unix"]}
"""The exact tables (and their columns) of a store; ``claims`` is added to older stores."""

LEASE_S = 3600.0
"""How long a claim on a case holds (seconds) without news from its owner. Every result an
owner records renews all its claims, so only a survey that stops recording (killed, or stuck on
one case for this long) loses them; a claim whose owner process is gone on this host is taken
over at once."""

SQLITE_HEADER = b"SQLite format 3\x00"


class StoreError(InputError):
    """The store cannot be used: missing directory, not an esail store, another schema
    version, damaged, or not writable."""


class Store:
    """A result store at ``path`` (``":memory:"`` for a throw-away one).

    ``create``: make the file if it does not exist (its directory must exist) and open it for
    writing (solving commands); with ``create=False`` a missing file is an error and the store
    is only read (export, summary): nothing in the file is changed.

    A file that is not an esail store, or is damaged, is refused before anything is written
    to it; a store that cannot be written is refused before any case is solved.
    """

    def __init__(self, path: str | Path, *, create: bool = True, name: str = "--store"):
        import secrets
        import socket

        self.path = str(path)
        self.name = name
        self.writable = create
        self.owner = f"{socket.gethostname()}:{os.getpid()}:{secrets.token_hex(4)}"
        self.db = None
        check_path(self.path, create=create, name=name)
        self._check_header()
        try:
            try:
                self._connect(readonly_directory=False)
            except sqlite3.OperationalError:
                if not self._readable_in_place():
                    raise
                self.close()
                self._connect(readonly_directory=True)
        except sqlite3.OperationalError as exc:
            self.close()
            raise StoreError(f"{name} {self.path}: cannot use the store ({exc}); check that the file "
                             "and its directory can be read and written.") from None
        except sqlite3.DatabaseError as exc:
            self.close()
            raise StoreError(f"{name} {self.path}: damaged or not an esail result store ({exc}); "
                             "choose another path (or restore the store from a copy).") from None
        except BaseException:
            self.close()
            raise

    def _connect(self, *, readonly_directory: bool) -> None:
        if readonly_directory:
            # SQLite cannot make the WAL index (-shm) in a read-only directory; with no -wal
            # file beside the store every committed row is in the file itself and no one can
            # be writing, so reading it as immutable sees all of it.
            from urllib.parse import quote

            uri = f"file:{quote(str(Path(self.path).resolve()))}?mode=ro&immutable=1"
            self.db = sqlite3.connect(uri, uri=True, isolation_level=None)
        else:
            self.db = sqlite3.connect(self.path, isolation_level=None, timeout=30.0)
        self.db.row_factory = sqlite3.Row
        self._init()

    def _readable_in_place(self) -> bool:
        """Whether a store that cannot be opened normally can be read as an immutable file: a
        read (not a write) of a store in a directory that takes no new files."""
        if self.writable or self.path == ":memory:":
            return False
        folder = Path(self.path).resolve().parent
        try:
            probe_dir(folder, self.name, self.path)
            return False  # the directory is writable: the failure is something else
        except StoreError:
            return not Path(self.path + "-wal").exists()

    def _check_header(self):
        if self.path == ":memory:" or not Path(self.path).is_file():
            return
        try:
            with open(self.path, "rb") as fh:
                head = fh.read(len(SQLITE_HEADER))
        except OSError as exc:
            raise StoreError(f"{self.name} {self.path}: cannot read it ({exc.strerror or exc}).") from None
        if head and head != SQLITE_HEADER:
            raise StoreError(f"{self.name} {self.path}: not an esail result store (not an SQLite "
                             "file); choose another path.")

    def _init(self):
        db = self.db
        tables = {r[0] for r in db.execute("SELECT name FROM sqlite_master WHERE type='table'")}
        if not tables:
            app_id = db.execute("PRAGMA application_id").fetchone()[0]
            if not self.writable or app_id not in (0, APPLICATION_ID):
                raise StoreError(f"{self.name} {self.path}: an SQLite file without tables"
                                 f"{'' if app_id in (0, APPLICATION_ID) else f' (application id {app_id:#x})'}, "
                                 "not an esail result store; choose another path.")
            self._create()
        else:
            self._check_ours(tables)
            if self.writable:
                self._check_writable()
                db.execute("CREATE TABLE IF NOT EXISTS claims (case_key TEXT PRIMARY KEY, owner TEXT, "
                           "expires_unix REAL)")
                db.execute("PRAGMA journal_mode=WAL")
        if self.writable:
            db.execute("PRAGMA synchronous=NORMAL")

    def _create(self):
        db = self.db
        db.execute("PRAGMA journal_mode=WAL")
        db.execute("BEGIN IMMEDIATE")
        db.execute(f"PRAGMA application_id={APPLICATION_ID}")
        db.execute("CREATE TABLE meta (key TEXT PRIMARY KEY, value TEXT)")
        db.execute(f"CREATE TABLE results ({', '.join(f'{c} {t}' for c, t in COLUMNS)})")
        db.execute("CREATE TABLE claims (case_key TEXT PRIMARY KEY, owner TEXT, expires_unix REAL)")
        db.execute("CREATE INDEX results_target ON results (target, ac_mm_s2, status)")
        now = _utc_now()
        db.executemany("INSERT INTO meta VALUES (?, ?)", [
            ("schema_version", str(SCHEMA_VERSION)), ("created_by", f"esail {__version__}"),
            ("created_utc", now)])
        db.execute("COMMIT")

    def _check_ours(self, tables: set) -> None:
        """Refuse, reading only, a file that is not an esail store of this schema or is damaged."""
        db = self.db
        where = f"{self.name} {self.path}"
        foreign = StoreError(f"{where}: an SQLite file but not an esail result store (tables "
                             f"{sorted(tables)}); choose another path.")
        app_id = db.execute("PRAGMA application_id").fetchone()[0]
        meta = {}
        if "meta" in tables and _columns(db, "meta") == TABLES["meta"]:
            meta = {k: v for k, v in db.execute("SELECT key, value FROM meta")}
        legacy = app_id == 0 and str(meta.get("created_by", "")).startswith("esail ")
        if app_id != APPLICATION_ID and not legacy:
            raise foreign
        version = meta.get("schema_version")
        if version != str(SCHEMA_VERSION):
            made = meta.get("created_by")
            raise StoreError(
                f"{where}: store schema version {version}"
                f"{' (written by ' + made + ')' if made else ''}, but esail {__version__} "
                f"reads version {SCHEMA_VERSION}; open it with the esail version that wrote it "
                "(e.g. to export it), or start a new store."
            )
        wrong = sorted(t for t in tables - {"sqlite_sequence"}
                       if t not in TABLES or _columns(db, t) != TABLES[t])
        missing = sorted({"meta", "results"} - tables)
        if wrong or missing:
            raise StoreError(f"{where}: an esail store whose tables do not match schema version "
                             f"{SCHEMA_VERSION} (unexpected {wrong or 'none'}, missing {missing or 'none'}); "
                             "choose another path.")
        problems = [r[0] for r in db.execute("PRAGMA quick_check(3)")]
        if problems != ["ok"]:
            raise StoreError(f"{where}: the store is damaged (SQLite quick_check: {'; '.join(problems)}); "
                             "restore it from a copy, or export what is readable and start a new store.")

    def _check_writable(self) -> None:
        """A real write (permission bits do not bind root; a read-only file or directory only
        shows when SQLite tries), so a store that would lose its results is refused before
        any case is solved. Marks a store made before the application id existed."""
        if self.path != ":memory:":
            probe_dir(Path(self.path).resolve().parent, self.name, self.path)
        db = self.db
        db.execute("BEGIN IMMEDIATE")
        try:
            db.execute("INSERT OR REPLACE INTO meta VALUES ('opened_utc', ?)", (_utc_now(),))
            if db.execute("PRAGMA application_id").fetchone()[0] != APPLICATION_ID:
                db.execute(f"PRAGMA application_id={APPLICATION_ID}")
            db.execute("COMMIT")
        except sqlite3.OperationalError as exc:
            if db.in_transaction:
                db.execute("ROLLBACK")
            raise StoreError(f"{self.name} {self.path}: cannot write to the store ({exc}); make the "
                             "file and its directory writable, or choose another path.") from None

    # -------------------------------------------------------------- claims
    def claim(self, key: str, *, solved=lambda status: status is not None,
              lease_s: float = LEASE_S) -> tuple[str | None, str]:
        """Take the case ``key`` for this store's owner, in one transaction, so that two
        surveys on one store split the work. Returns (stored status, verdict) with verdict
        "solved" (``solved(status)`` is true: nothing to do), "taken" (another live owner holds
        an unexpired claim) or "claimed"."""
        db = self.db
        db.execute("BEGIN IMMEDIATE")
        try:
            row = db.execute("SELECT status FROM results WHERE case_key=?", (key,)).fetchone()
            status = None if row is None else row[0]
            if solved(status):
                verdict = "solved"
            else:
                held = db.execute("SELECT owner, expires_unix FROM claims WHERE case_key=?", (key,)).fetchone()
                now = time.time()
                if held is not None and held[0] != self.owner and held[1] > now and _owner_alive(held[0]):
                    verdict = "taken"
                else:
                    db.execute("INSERT OR REPLACE INTO claims VALUES (?, ?, ?)", (key, self.owner, now + lease_s))
                    verdict = "claimed"
            db.execute("COMMIT")
        except BaseException:
            if db.in_transaction:
                db.execute("ROLLBACK")
            raise
        return status, verdict

    def release(self) -> None:
        """Drop every claim this owner holds (an interrupted survey leaves nothing held)."""
        if self.db is not None and self.writable:
            self.db.execute("DELETE FROM claims WHERE owner=?", (self.owner,))

    # -------------------------------------------------------------- writing (parent only)
    def record(self, result: dict, *, keep_better: bool = False) -> bool:
        """Insert or replace one case's result, release its claim and renew this owner's other
        claims, in one transaction; ``attempts`` counts runs.

        ``keep_better``: a verified row is only replaced by a verified, shorter flight.
        Returns whether the row was written.
        """
        db = self.db
        key = result["case_key"]
        db.execute("BEGIN IMMEDIATE")
        try:
            written = self._upsert(result, keep_better)
            db.execute("DELETE FROM claims WHERE case_key=? AND owner=?", (key, self.owner))
            db.execute("UPDATE claims SET expires_unix=? WHERE owner=?", (time.time() + LEASE_S, self.owner))
            db.execute("COMMIT")
        except BaseException:
            if db.in_transaction:
                db.execute("ROLLBACK")
            raise
        return written

    def _upsert(self, result: dict, keep_better: bool) -> bool:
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
        self.db.execute(sql, [row[c] for c in names])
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
        return None if r is None else _typed(r)

    def rows(self, where: str = "", params=(), *, solutions: bool = False, order: str = "departure, target, ac_mm_s2, method, depart_et, case_key"):
        """Iterate rows as dicts (a cursor: memory stays flat for any store size)."""
        cols = SUMMARY_COLUMNS + (["solution_json"] if solutions else [])
        sql = f"SELECT {', '.join(cols)} FROM results {('WHERE ' + where) if where else ''} ORDER BY {order}"
        for r in self.db.execute(sql, params):
            yield _typed(r)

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
            try:
                self.release()
            except sqlite3.Error:
                pass  # closing must not hide the error that got us here
            finally:
                db.close()
                self.db = None

    def __enter__(self):
        return self

    def __exit__(self, exc_type, exc, tb):
        self.close()
        error = self.error_of(exc) if isinstance(exc, sqlite3.Error) else None
        if error is not None:
            raise error from exc

    def error_of(self, exc: sqlite3.Error) -> "StoreError | None":
        """The one-line :class:`StoreError` for an SQLite error met while using the store, or
        None for esail's own misuse of SQLite (a bug, reported as such).

        ``PRAGMA quick_check`` at opening reads only the b-tree structure, so damage inside
        pages (or a file changed since) can still surface at any later query, as a plain
        ``sqlite3.DatabaseError`` ("database disk image is malformed"); that is the file's
        state, not a bug of esail. An ``OperationalError`` (locked, I/O error, disk full) is
        the machine's, except a text that is not UTF-8 (damaged bytes inside a row)."""
        where = f"{self.name} {self.path}"
        if isinstance(exc, sqlite3.OperationalError) and not str(exc).startswith("Could not decode"):
            return StoreError(f"{where}: cannot use the store ({exc}); check the disk, and that no "
                              "other program holds the store locked.")
        if isinstance(exc, (sqlite3.ProgrammingError, sqlite3.InterfaceError, sqlite3.IntegrityError)):
            return None
        return StoreError(f"{where}: the store is damaged ({exc}); restore it from a copy, or "
                          "export what is readable and start a new store.")


def check_path(path: str, *, create: bool = True, name: str = "--store") -> None:
    """Raise :class:`StoreError` if ``path`` cannot hold a store (checked before anything
    runs). ``create``: the store may be made, and will be written, so its directory must take
    new files (SQLite's journal lives beside the store)."""
    if str(path) == ":memory:":
        return
    p = Path(path)
    if p.is_dir():
        raise StoreError(f"{name} {path}: is a directory; give a file path such as {p / 'results.sqlite'}.")
    parent = p.resolve().parent
    if not p.exists():
        if not create:
            raise StoreError(f"{name} {path}: no such store.")
        if not parent.is_dir():
            raise StoreError(
                f"{name} {path}: the directory {parent} does not exist; "
                "create it first or choose another path."
            )
    if create:
        probe_dir(parent, name, path)


def probe_dir(directory: Path, name: str, path: str) -> None:
    """Create and delete a file in ``directory`` (:func:`esail.solution.probe_writable`)."""
    from ..solution import probe_writable

    try:
        probe_writable(directory)
    except OSError as exc:
        raise StoreError(f"{name} {path}: cannot create files in {directory} ({exc.strerror or exc}); "
                         "choose a writable directory.") from None


def _typed(row) -> dict:
    out = dict(row)
    for c in BOOL_COLUMNS:
        if out.get(c) is not None:
            out[c] = bool(out[c])
    return out


def _columns(db, table: str) -> list[str]:
    return [r[1] for r in db.execute(f"PRAGMA table_info({table})")]


def _owner_alive(owner: str) -> bool:
    """Whether the survey that holds a claim may still be running: False only when it ran on
    this host and its process is gone (elsewhere, the lease decides)."""
    import socket

    host, _, rest = owner.partition(":")
    pid = rest.split(":", 1)[0]
    if host != socket.gethostname() or not pid.isdigit():
        return True
    try:
        os.kill(int(pid), 0)
    except ProcessLookupError:
        return False
    except OSError:
        return True
    return True


def _utc_now() -> str:
    return _dt.datetime.now(_dt.timezone.utc).strftime("%Y-%m-%dT%H:%M:%SZ")
