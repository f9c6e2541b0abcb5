"""The case library: what past recoveries did and whether it worked, in a SQLite file.

SFX-EH's recovery cases are fixed knowledge; the paper asks for learning from experience (section
5).  Each handled round is stored with its failure signature (failure kinds, suspects, known
pre-condition states, plan), its classification, the scheme applied, the belief after repair and
whether the repaired plan went on fusing.  On a later exception with the same signature the
handler tries the remembered successful scheme first, orders the tests to confirm the remembered
cause first, demotes schemes that failed, and offers repaired plans that worked to plan selection.

Every write is one SQLite transaction (WAL journal, busy timeout), so two handlers on one file lose
nothing and a crash mid-write leaves the previous contents intact.  A file that is not a case
library is reported, never overwritten.
"""

from __future__ import annotations

import json
import logging
import os
import sqlite3
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Iterator, Mapping, Sequence

from .errors import CaseLibraryError

log = logging.getLogger(__name__)

APPLICATION = "sfxeh-case-library"
SCHEMA_VERSION = 1
_SCHEMA = """
CREATE TABLE IF NOT EXISTS meta (key TEXT PRIMARY KEY, value TEXT NOT NULL);
CREATE TABLE IF NOT EXISTS cases (
    id INTEGER PRIMARY KEY AUTOINCREMENT,
    created REAL NOT NULL,
    knowledge TEXT NOT NULL,
    percept TEXT NOT NULL,
    signature TEXT NOT NULL,
    signature_json TEXT NOT NULL,
    causes_json TEXT NOT NULL,
    schemes_json TEXT NOT NULL,
    action TEXT NOT NULL,
    plan_json TEXT,
    belief_json TEXT,
    success INTEGER NOT NULL
);
CREATE INDEX IF NOT EXISTS cases_by_signature ON cases (knowledge, signature);
"""


def default_path() -> Path:
    """``$SFXEH_CASE_LIBRARY``, else ``cases.sqlite`` in the user's data directory."""
    override = os.environ.get("SFXEH_CASE_LIBRARY")
    if override:
        return Path(override)
    from platformdirs import user_data_dir

    return Path(user_data_dir("sfxeh", appauthor=False)) / "cases.sqlite"


@dataclass(frozen=True)
class Signature:
    """What makes two exceptions "the same" for learning."""

    plan: str
    kinds: tuple[str, ...]
    suspects: tuple[str, ...]
    environment: tuple[tuple[str, str], ...]

    def key(self) -> str:
        return json.dumps(self.as_dict(), sort_keys=True)

    def as_dict(self) -> dict[str, Any]:
        return {"plan": self.plan, "kinds": list(self.kinds), "suspects": list(self.suspects),
                "environment": dict(self.environment)}


@dataclass(frozen=True)
class Memory:
    """What the library recalls for one signature."""

    #: cause key → scheme that worked for it, most recent success first
    worked: Mapping[str, str] = field(default_factory=dict)
    #: cause key → schemes that were applied and whose repaired plan failed again
    failed: Mapping[str, tuple[str, ...]] = field(default_factory=dict)
    #: tests that confirmed the remembered successful causes
    tests: tuple[str, ...] = ()
    #: repaired plans that went on fusing, as stored JSON
    plans: tuple[Mapping[str, Any], ...] = ()
    cases: int = 0

    @property
    def empty(self) -> bool:
        return self.cases == 0


@dataclass(frozen=True)
class StoredCase:
    id: int
    created: float
    knowledge: str
    percept: str
    signature: Mapping[str, Any]
    causes: Sequence[Mapping[str, Any]]
    schemes: Sequence[Sequence[str]]
    action: str
    plan: Mapping[str, Any] | None
    belief: Mapping[str, Any] | None
    success: bool

    def as_dict(self) -> dict[str, Any]:
        return {"id": self.id, "created": self.created, "knowledge": self.knowledge,
                "percept": self.percept, "signature": dict(self.signature),
                "causes": [dict(c) for c in self.causes], "schemes": [list(s) for s in self.schemes],
                "action": self.action, "plan": self.plan, "belief": self.belief,
                "success": self.success}


def _cause_test(cause: Mapping[str, Any]) -> str | None:
    if cause.get("type") == "environmental_change" and cause.get("precondition"):
        return f"challenge:{cause['precondition']}"
    if cause.get("type") == "sensor_malfunction" and cause.get("sensors"):
        return f"diagnostic:{cause['sensors'][0]}"
    return None


class CaseLibrary:
    """A case library file.  Safe to share between handlers and processes."""

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        self._local = threading.local()
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise CaseLibraryError(f"case library {self.path}: cannot create its folder: {exc}") from exc
        self._check_or_create()

    # -- connection handling ---------------------------------------------------------------

    def _connect(self) -> sqlite3.Connection:
        connection = getattr(self._local, "connection", None)
        if connection is None:
            try:
                connection = sqlite3.connect(str(self.path), timeout=30.0, isolation_level=None)
                connection.execute("PRAGMA busy_timeout = 30000")
            except sqlite3.Error as exc:
                raise CaseLibraryError(f"case library {self.path}: cannot open: {exc}") from exc
            self._local.connection = connection
        return connection

    def close(self) -> None:
        connection = getattr(self._local, "connection", None)
        if connection is not None:
            connection.close()
            self._local.connection = None

    def _transaction(self) -> "_Transaction":
        return _Transaction(self._connect(), self.path)

    def _check_or_create(self) -> None:
        existed = self.path.exists() and self.path.stat().st_size > 0
        try:
            connection = self._connect()
            if existed:
                tables = {row[0] for row in connection.execute(
                    "SELECT name FROM sqlite_master WHERE type = 'table'")}
                if "meta" not in tables:
                    raise CaseLibraryError(
                        f"{self.path} is not an sfxeh case library (a SQLite file without our "
                        "tables); refusing to write into it")
                meta = dict(connection.execute("SELECT key, value FROM meta"))
                if meta.get("application") != APPLICATION:
                    raise CaseLibraryError(f"{self.path} is not an sfxeh case library "
                                           f"(application {meta.get('application')!r})")
                if int(meta.get("schema", "0")) > SCHEMA_VERSION:
                    raise CaseLibraryError(f"{self.path} was written by a newer sfxeh (schema "
                                           f"{meta.get('schema')}, this one reads {SCHEMA_VERSION})")
                return
            connection.execute("PRAGMA journal_mode = WAL")
            with self._transaction() as tx:
                tx.executescript_statements(_SCHEMA)
                tx.execute("INSERT OR IGNORE INTO meta VALUES ('application', ?)", (APPLICATION,))
                tx.execute("INSERT OR IGNORE INTO meta VALUES ('schema', ?)", (str(SCHEMA_VERSION),))
        except sqlite3.DatabaseError as exc:
            raise CaseLibraryError(f"{self.path} is corrupt or not a SQLite file: {exc}") from exc

    # -- the API ------------------------------------------------------------------------------

    def record(self, knowledge: str, percept: str, signature: Signature,
               causes: Sequence[Mapping[str, Any]], schemes: Sequence[tuple[str, str]],
               action: str, plan: Mapping[str, Any] | None, belief: Mapping[str, Any] | None,
               success: bool) -> int:
        try:
            with self._transaction() as tx:
                cursor = tx.execute(
                    "INSERT INTO cases (created, knowledge, percept, signature, signature_json, "
                    "causes_json, schemes_json, action, plan_json, belief_json, success) "
                    "VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?)",
                    (time.time(), knowledge, percept, signature.key(),
                     json.dumps(signature.as_dict()), json.dumps(list(causes)),
                     json.dumps([list(s) for s in schemes]), action,
                     json.dumps(plan) if plan is not None else None,
                     json.dumps(belief) if belief is not None else None, int(success)))
                return int(cursor.lastrowid or 0)
        except sqlite3.Error as exc:
            raise CaseLibraryError(f"case library {self.path}: cannot record a case: {exc}") from exc

    def recall(self, knowledge: str, signature: Signature) -> Memory:
        rows = self._rows("WHERE knowledge = ? AND signature = ? ORDER BY id DESC",
                          (knowledge, signature.key()))
        worked: dict[str, str] = {}
        failed: dict[str, list[str]] = {}
        tests: list[str] = []
        plans: list[Mapping[str, Any]] = []
        for case in rows:
            for key, scheme in case.schemes:
                if case.success:
                    worked.setdefault(key, scheme)
                elif scheme not in failed.setdefault(key, []):
                    failed[key].append(scheme)
            if case.success:
                for cause in case.causes:
                    test = _cause_test(cause)
                    if test and test not in tests:
                        tests.append(test)
        for case in self._rows("WHERE knowledge = ? AND success = 1 AND plan_json IS NOT NULL "
                               "ORDER BY id DESC", (knowledge,)):
            if case.plan and case.plan not in plans:
                plans.append(case.plan)
        return Memory(worked, {k: tuple(v) for k, v in failed.items()}, tuple(tests),
                      tuple(plans), len(rows))

    def cases(self) -> list[StoredCase]:
        return self._rows("ORDER BY id", ())

    def get(self, case_id: int) -> StoredCase | None:
        found = self._rows("WHERE id = ?", (case_id,))
        return found[0] if found else None

    def forget(self, case_ids: Sequence[int] | None = None) -> int:
        """Delete the given cases (all when None); returns how many went."""
        try:
            with self._transaction() as tx:
                if case_ids is None:
                    cursor = tx.execute("DELETE FROM cases")
                else:
                    marks = ",".join("?" for _ in case_ids)
                    cursor = tx.execute(f"DELETE FROM cases WHERE id IN ({marks})", tuple(case_ids))
                return cursor.rowcount
        except sqlite3.Error as exc:
            raise CaseLibraryError(f"case library {self.path}: cannot forget: {exc}") from exc

    def _rows(self, where: str, params: tuple[Any, ...]) -> list[StoredCase]:
        try:
            rows = self._connect().execute(
                "SELECT id, created, knowledge, percept, signature_json, causes_json, "
                f"schemes_json, action, plan_json, belief_json, success FROM cases {where}",
                params).fetchall()
        except sqlite3.Error as exc:
            raise CaseLibraryError(f"case library {self.path}: cannot read: {exc}") from exc
        out = []
        for row in rows:
            try:
                out.append(StoredCase(
                    id=row[0], created=row[1], knowledge=row[2], percept=row[3],
                    signature=json.loads(row[4]), causes=json.loads(row[5]),
                    schemes=[tuple(s) for s in json.loads(row[6])], action=row[7],
                    plan=json.loads(row[8]) if row[8] else None,
                    belief=json.loads(row[9]) if row[9] else None, success=bool(row[10])))
            except (ValueError, TypeError) as exc:
                log.warning("case library %s: case %s is unreadable (%s); ignored", self.path,
                            row[0], exc)
        return out


class _Transaction:
    """``BEGIN IMMEDIATE`` … ``COMMIT``: one writer at a time, all or nothing."""

    def __init__(self, connection: sqlite3.Connection, path: Path) -> None:
        self.connection = connection
        self.path = path

    def __enter__(self) -> "_Transaction":
        self.connection.execute("BEGIN IMMEDIATE")
        return self

    def __exit__(self, kind: Any, value: Any, traceback: Any) -> None:
        if kind is None:
            self.connection.execute("COMMIT")
        else:
            self.connection.execute("ROLLBACK")

    def execute(self, sql: str, params: tuple[Any, ...] = ()) -> sqlite3.Cursor:
        return self.connection.execute(sql, params)

    def executescript_statements(self, script: str) -> None:
        for statement in _statements(script):
            self.connection.execute(statement)


def _statements(script: str) -> Iterator[str]:
    for part in script.split(";"):
        if part.strip():
            yield part.strip()


__all__ = ["CaseLibrary", "Memory", "Signature", "StoredCase", "default_path"]
