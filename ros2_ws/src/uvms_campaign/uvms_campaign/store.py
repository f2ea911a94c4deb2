"""The campaign's results: one SQLite file, DIR/campaign.sqlite.

Why SQLite: it is in the Python standard library (no dependency), every row commits atomically (a SIGKILL
loses at most the runs in flight, never a stored row), a PRIMARY KEY on run_id makes a duplicate
impossible, and `sqlite3`, DuckDB, pandas.read_sql, Datasette or any SQL tool read the file as it is.

Tables
  meta(key TEXT PRIMARY KEY, value TEXT)        spec (canonical JSON), spec_digest, base_source (the
                                                  completed base scenario, JSON), varied keys, version,
                                                  current_limit_mps (the base scenario's physical limit
                                                  of current rejection, uvms_campaign.current_limit)
  sessions(session INTEGER PRIMARY KEY, started REAL, finished REAL, workers INTEGER, scheduler TEXT,
           host TEXT)                             one per `campaign run` invocation (unix times, s)
  runs(run_id TEXT PRIMARY KEY, sample_id, cell, label, seed, status, reason, <metrics>, wall_s,
       session, finished_at, overrides TEXT (JSON), draws TEXT (JSON), "<varied key>" ...)
       one row per run; each varied key also has its own column (quoted dotted name) holding the draw
       (a number, a choice index, or JSON text for independent list entries); a store made before a
       column existed gets it (null in its old rows) when a campaign run opens it
  limits(key TEXT PRIMARY KEY, direction TEXT, omega REAL, limit_mps REAL, wall_s REAL, finished_at REAL)
                                                  the physical limits along the currents' own directions
                                                  (law along_limit, uvms_campaign.current_limit)
  twins(run_id TEXT PRIMARY KEY, <TWIN_COLUMNS>)  the graph twins of runs (uvms_campaign.twins)
"""

from __future__ import annotations

import json
import os
import socket
import sqlite3
import time
from collections.abc import Iterable, Mapping

from .rows import BOOL_COLUMNS, METRIC_COLUMNS

DB_NAME = "campaign.sqlite"
SCHEMA_VERSION = "1"
FIXED_COLUMNS = (
    "run_id",
    "sample_id",
    "cell",
    "label",
    "seed",
    "status",
    "reason",
    *METRIC_COLUMNS,
    "wall_s",
    "session",
    "finished_at",
    "overrides",
    "draws",
)


LIMIT_COLUMNS = ("key", "direction", "omega", "limit_mps", "wall_s", "finished_at")
TWIN_COLUMNS = (
    "run_id",
    "sample_id",
    "label",
    "status",  # ok | failed (the graph run did not finish or its bag could not be read)
    "reason",
    "duration_s",  # sim s of the graph run (and of its headless twin)
    "periods",  # control periods of the headless twin
    "periods_compared",  # of them with a recorded tau at the same stamp
    "max_abs_diff",  # max |tau_graph - tau_headless| over the compared periods
    "lockstep_timeouts",  # the simulator's lockstep timeouts (0: every period waited for its tau)
    "graph_safe",
    "graph_bounds_kept",
    "graph_certified",
    "graph_certified_fraction",
    "graph_violations",  # JSON list
    "headless_safe",  # the headless twin (the same scenario and duration, rerun)
    "headless_bounds_kept",
    "headless_certified",
    "headless_certified_fraction",
    "headless_violations",
    "row_verdict_equal",  # the headless rerun's verdict equals the stored row's (full duration only)
    "wall_s",
    "finished_at",
)
TWIN_BOOL_COLUMNS = tuple(c for c in TWIN_COLUMNS if c.endswith(("_safe", "_bounds_kept", "_certified")))


class StoreError(RuntimeError):
    """The directory holds another campaign, or the file is not a campaign store (one line)."""


def _q(name: str) -> str:
    return '"' + name.replace('"', '""') + '"'


def db_path(out_dir) -> str:
    return os.path.join(os.fspath(out_dir), DB_NAME)


class CampaignStore:
    """Open (creating if needed) DIR/campaign.sqlite. Writes only from the process that opened it."""

    def __init__(self, out_dir, create: bool = True):
        self.path = db_path(out_dir)
        if not create and not os.path.isfile(self.path):
            raise StoreError(f"{out_dir}: no {DB_NAME} (not a campaign directory)")
        os.makedirs(os.fspath(out_dir), exist_ok=True)
        self.db = sqlite3.connect(self.path, timeout=30.0)
        try:
            self.db.execute("PRAGMA journal_mode=WAL")
            self.db.execute("PRAGMA synchronous=NORMAL")
            self.db.execute("CREATE TABLE IF NOT EXISTS meta (key TEXT PRIMARY KEY, value TEXT)")
            self.db.commit()
        except sqlite3.DatabaseError as exc:
            self.db.close()
            raise StoreError(f"{self.path}: not a campaign store ({exc})") from None

    def close(self) -> None:
        self.db.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    # ------------------------------------------------------------------ campaign identity
    def meta(self, key: str, default=None):
        row = self.db.execute("SELECT value FROM meta WHERE key = ?", (key,)).fetchone()
        return default if row is None else json.loads(row[0])

    def initialise(
        self,
        spec_canonical: Mapping,
        digest: str,
        base_source: Mapping,
        varied: Iterable[str],
        current_limit_mps: float,
    ):
        """First run: record the spec, the physical current limit of its base scenario and create the
        tables; later runs: refuse a different spec (and record the limit in a store made before it was)."""
        old = self.meta("spec_digest")
        if old is not None and old != digest:
            raise StoreError(
                f"{os.path.dirname(self.path)} holds campaign {old}, not this spec ({digest}); "
                "use another --out directory"
            )
        varied = list(varied)
        if old is None:
            with self.db:
                for key, value in (
                    ("version", SCHEMA_VERSION),
                    ("spec", spec_canonical),
                    ("spec_digest", digest),
                    ("base_source", base_source),
                    ("varied", varied),
                    ("current_limit_mps", current_limit_mps),
                ):
                    self.db.execute("INSERT INTO meta VALUES (?, ?)", (key, json.dumps(value)))
                cols = [f"{c} TEXT PRIMARY KEY" if c == "run_id" else c for c in FIXED_COLUMNS]
                cols += [_q(k) for k in varied]
                self.db.execute(f"CREATE TABLE IF NOT EXISTS runs ({', '.join(cols)})")
                self.db.execute(
                    "CREATE TABLE IF NOT EXISTS sessions (session INTEGER PRIMARY KEY, started REAL, "
                    "finished REAL, workers INTEGER, scheduler TEXT, host TEXT)"
                )
        else:
            if self.meta("current_limit_mps") is None:
                with self.db:
                    self.db.execute(
                        "INSERT OR REPLACE INTO meta VALUES (?, ?)",
                        ("current_limit_mps", json.dumps(current_limit_mps)),
                    )
            self._add_missing_columns()
        self.ensure_side_tables()

    def _add_missing_columns(self) -> None:
        """A store made before a column existed: add it (its old rows hold null)."""
        have = {r[1] for r in self.db.execute("PRAGMA table_info(runs)")}
        missing = [c for c in FIXED_COLUMNS if c not in have]
        if missing:
            with self.db:
                for c in missing:
                    self.db.execute(f"ALTER TABLE runs ADD COLUMN {_q(c)}")

    def ensure_side_tables(self) -> None:
        with self.db:
            cols = ", ".join(f"{c} TEXT PRIMARY KEY" if c == "key" else c for c in LIMIT_COLUMNS)
            self.db.execute(f"CREATE TABLE IF NOT EXISTS limits ({cols})")
            cols = ", ".join(f"{c} TEXT PRIMARY KEY" if c == "run_id" else c for c in TWIN_COLUMNS)
            self.db.execute(f"CREATE TABLE IF NOT EXISTS twins ({cols})")

    def _has_table(self, name: str) -> bool:
        q = "SELECT 1 FROM sqlite_master WHERE type = 'table' AND name = ?"
        return self.db.execute(q, (name,)).fetchone() is not None

    # ------------------------------------------------------------------ limits and twins
    def limits(self) -> dict:
        """key -> limit_mps of every stored limit (empty for a store without the table)."""
        if not self._has_table("limits"):
            return {}
        return dict(self.db.execute("SELECT key, limit_mps FROM limits"))

    def add_limit(self, result: Mapping) -> None:
        with self.db:
            self.db.execute(
                "INSERT OR REPLACE INTO limits VALUES (?, ?, ?, ?, ?, ?)",
                (
                    result["key"],
                    json.dumps(result["direction"]),
                    float(result["omega"]),
                    float(result["limit_mps"]),
                    float(result.get("wall_s") or 0.0),
                    time.time(),
                ),
            )

    def twins(self) -> list[dict]:
        """Every stored twin row (empty for a store without the table), by run_id."""
        if not self._has_table("twins"):
            return []
        cur = self.db.execute("SELECT * FROM twins ORDER BY run_id")
        names = [d[0] for d in cur.description]
        return [dict(zip(names, r, strict=True)) for r in cur.fetchall()]

    def add_twin(self, row: Mapping) -> None:
        """Insert or replace one twin row (a twin run again replaces its row)."""
        self.ensure_side_tables()
        values = {c: row.get(c) for c in TWIN_COLUMNS}
        values["finished_at"] = time.time()
        for k in TWIN_BOOL_COLUMNS + ("row_verdict_equal",):
            if values.get(k) is not None:
                values[k] = int(bool(values[k]))
        cols = list(values)
        sql = f"INSERT OR REPLACE INTO twins ({', '.join(cols)}) VALUES ({', '.join('?' * len(cols))})"
        with self.db:
            self.db.execute(sql, [values[c] for c in cols])

    # ------------------------------------------------------------------ sessions and rows
    def start_session(self, workers: int, scheduler: str | None) -> int:
        with self.db:
            cur = self.db.execute(
                "INSERT INTO sessions (started, finished, workers, scheduler, host) "
                "VALUES (?, NULL, ?, ?, ?)",
                (time.time(), int(workers), scheduler, socket.gethostname()),
            )
        return int(cur.lastrowid)

    def finish_session(self, session: int) -> None:
        with self.db:
            self.db.execute("UPDATE sessions SET finished = ? WHERE session = ?", (time.time(), session))

    def done_ids(self) -> set[str]:
        return {r[0] for r in self.db.execute("SELECT run_id FROM runs")}

    def add(self, row: Mapping, session: int, overrides: Mapping, draws: Mapping) -> None:
        """Insert one run row in its own transaction (a duplicate run_id raises sqlite3.IntegrityError)."""
        values = {c: row.get(c) for c in FIXED_COLUMNS}
        values.update(
            session=session,
            finished_at=time.time(),
            overrides=json.dumps(overrides),
            draws=json.dumps(draws),
        )
        for k, v in draws.items():
            values[k] = json.dumps(v) if isinstance(v, (list, tuple)) else v
        for k in BOOL_COLUMNS:
            if values.get(k) is not None:
                values[k] = int(bool(values[k]))
        cols = list(values)
        sql = f"INSERT INTO runs ({', '.join(_q(c) for c in cols)}) VALUES ({', '.join('?' * len(cols))})"
        with self.db:
            self.db.execute(sql, [values[c] for c in cols])

    # ------------------------------------------------------------------ reading
    def rows(self) -> list[dict]:
        """Every run row as a dict (columns by name), ordered by sample and label."""
        cur = self.db.execute("SELECT * FROM runs ORDER BY sample_id, label")
        names = [d[0] for d in cur.description]
        return [dict(zip(names, r, strict=True)) for r in cur.fetchall()]

    def row(self, run_id: str) -> dict | None:
        cur = self.db.execute("SELECT * FROM runs WHERE run_id = ?", (run_id,))
        r = cur.fetchone()
        return None if r is None else dict(zip([d[0] for d in cur.description], r, strict=True))

    def sessions(self) -> list[dict]:
        cur = self.db.execute("SELECT * FROM sessions ORDER BY session")
        names = [d[0] for d in cur.description]
        return [dict(zip(names, r, strict=True)) for r in cur.fetchall()]

    def wall_s(self) -> float:
        """Wall time of all sessions; a killed session ends at its last stored row."""
        total = 0.0
        for s in self.sessions():
            end = s["finished"]
            if end is None:
                last = self.db.execute(
                    "SELECT MAX(finished_at) FROM runs WHERE session = ?", (s["session"],)
                ).fetchone()[0]
                end = last if last is not None else s["started"]
            total += max(0.0, float(end) - float(s["started"]))
        return total
