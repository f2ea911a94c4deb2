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
       (a number, a choice index, or JSON text for independent list entries)
"""

from __future__ import annotations

import json
import os
import socket
import sqlite3
import time
from collections.abc import Iterable, Mapping

from .rows import METRIC_COLUMNS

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
        elif self.meta("current_limit_mps") is None:
            with self.db:
                self.db.execute(
                    "INSERT OR REPLACE INTO meta VALUES (?, ?)",
                    ("current_limit_mps", json.dumps(current_limit_mps)),
                )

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
        for k in ("contact_lost", "k_outside_range", "safe"):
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
