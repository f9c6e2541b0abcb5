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

The file is data from anywhere (shared between robots, copied from a colleague), so it is read as
untrusted: a file holding any schema object sfxeh does not create (a trigger, a view, another table
or index) is refused before anything runs on it, since SQLite would run a trigger's or view's SQL
inside our own statements; a stored case of the wrong shape (invalid JSON, a cause that is not a
mapping, NULLs) is skipped with a warning.  Recall is aggregated by SQLite over the most recent
``RECALL_WINDOW`` cases of the signature, so its time and memory do not grow with the library.
"""

from __future__ import annotations

import json
import logging
import math
import os
import sqlite3
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Iterator, Mapping, Sequence

from ..common.errors import CaseLibraryError
from ..fusion.vocabulary import challenge_name, diagnostic_name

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
CREATE INDEX IF NOT EXISTS cases_by_outcome ON cases (knowledge, success);
"""
#: Schema objects SQLite makes on its own for the tables above (no SQL of their own to compare).
_IMPLICIT = {("table", "sqlite_sequence"), ("index", "sqlite_autoindex_meta_1")}
#: Recall weighs the most recent cases of a failure signature, at most this many: older
#: experience is not consulted.
RECALL_WINDOW = 500
#: Repaired plans offered to plan selection, at most: the most recently successful ones.
RECALL_PLANS = 20
#: Cause keys with their schemes, and tests, recalled at most.
RECALL_ITEMS = 200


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
    #: past cases weighed: those of the signature, at most the ``RECALL_WINDOW`` most recent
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
        return challenge_name(cause['precondition'])
    if cause.get("type") == "sensor_malfunction" and cause.get("sensors"):
        return diagnostic_name(cause['sensors'][0])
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
                objects = connection.execute("SELECT type, name, sql FROM sqlite_master").fetchall()
                if ("table", "meta") not in {(kind, name) for kind, name, _ in objects}:
                    raise CaseLibraryError(
                        f"{self.path} is not an sfxeh case library (a SQLite file without our "
                        "tables); refusing to write into it")
                missing = _check_objects(self.path, objects)
                meta = dict(connection.execute(
                    "SELECT key, value FROM meta WHERE key IN ('application', 'schema')"))
                if meta.get("application") != APPLICATION:
                    raise CaseLibraryError(f"{self.path} is not an sfxeh case library "
                                           f"(application {meta.get('application')!r})")
                if int(meta.get("schema", "0")) > SCHEMA_VERSION:
                    raise CaseLibraryError(f"{self.path} was written by a newer sfxeh (schema "
                                           f"{meta.get('schema')}, this one reads {SCHEMA_VERSION})")
                self._add_indexes(missing)
                return
            connection.execute("PRAGMA journal_mode = WAL")
            with self._transaction() as tx:
                tx.executescript_statements(_SCHEMA)
                tx.execute("INSERT OR IGNORE INTO meta VALUES ('application', ?)", (APPLICATION,))
                tx.execute("INSERT OR IGNORE INTO meta VALUES ('schema', ?)", (str(SCHEMA_VERSION),))
        except sqlite3.DatabaseError as exc:
            raise CaseLibraryError(f"{self.path} is corrupt or not a SQLite file: {exc}") from exc

    def _add_indexes(self, statements: Sequence[str]) -> None:
        """Indexes a library written by an earlier sfxeh lacks (they only speed up recall)."""
        for statement in statements:
            try:
                with self._transaction() as tx:
                    tx.execute(statement)
            except sqlite3.Error as exc:  # a read-only file is still readable
                log.debug("case library %s: cannot add an index (%s)", self.path, exc)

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
        """What the library remembers for ``signature``, aggregated by SQLite.

        Only the most recent ``RECALL_WINDOW`` cases of the signature are weighed (``cases``
        counts those of the right shape), and at most ``RECALL_ITEMS`` schemes and tests and
        ``RECALL_PLANS`` plans come back, so neither time nor memory grows with the library.
        """
        try:
            connection = self._connect()
            rows = connection.execute(_RECALL, (knowledge, signature.key(), RECALL_WINDOW,
                                                RECALL_ITEMS, RECALL_ITEMS)).fetchall()
            stored_plans = connection.execute(
                _PLANS, (knowledge, RECALL_WINDOW, RECALL_PLANS)).fetchall()
        except sqlite3.Error as exc:
            raise CaseLibraryError(f"case library {self.path}: cannot recall: {exc}") from exc
        (_, weighed, unreadable, _, _), *items = rows  # "window" sorts first
        if unreadable:
            log.warning("case library %s: %d case(s) with this failure signature are of the wrong "
                        "shape and were ignored (`sfxeh cases list` names them)", self.path,
                        unreadable)
        worked: dict[str, str] = {}
        failed: dict[str, list[str]] = {}
        tests: list[str] = []
        for what, first, second, third, _ in items:  # each kind newest first
            if what == "scheme" and third:
                worked.setdefault(first, second)
            elif what == "scheme" and second not in failed.setdefault(first, []):
                failed[first].append(second)
            elif what == "cause":
                test = _cause_test({"type": first, "precondition": second,
                                    "sensors": [third] if third is not None else []})
                if test and test not in tests:
                    tests.append(test)
        plans: list[Mapping[str, Any]] = []
        for case_id, text in stored_plans:
            try:
                plan = _object(json.loads(text), "plan")
            except ValueError as exc:
                log.warning("case library %s: case %s is skipped: %s", self.path, case_id, exc)
                continue
            if plan and plan not in plans:
                plans.append(plan)
        return Memory(worked, {k: tuple(v) for k, v in failed.items()}, tuple(tests),
                      tuple(plans), weighed - unreadable)

    def settle(self, case_id: int, success: bool) -> bool:
        """Set whether a recorded case's repair worked, once it is known (a perceptual process
        knows after its repaired plan has fused for some cycles, or failed again).  A repair
        that did not work keeps no plan, so plan selection is never offered it.  False when no
        case has that id (forgotten meanwhile)."""
        try:
            with self._transaction() as tx:
                cursor = tx.execute(
                    "UPDATE cases SET success = ?, plan_json = CASE WHEN ? THEN plan_json END "
                    "WHERE id = ?", (int(success), int(success), int(case_id)))
                return cursor.rowcount > 0
        except sqlite3.Error as exc:
            raise CaseLibraryError(f"case library {self.path}: cannot settle case {case_id}: "
                                   f"{exc}") from exc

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
        """The cases ``where`` selects; a case of the wrong shape is skipped with a warning."""
        out = []
        try:
            cursor = self._connect().execute(
                "SELECT id, created, knowledge, percept, signature_json, causes_json, "
                f"schemes_json, action, plan_json, belief_json, success FROM cases {where}",
                params)
            for row in cursor:
                try:
                    out.append(_stored_case(row))
                except ValueError as exc:
                    log.warning("case library %s: case %s is skipped: %s", self.path, row[0], exc)
        except sqlite3.Error as exc:
            raise CaseLibraryError(f"case library {self.path}: cannot read: {exc}") from exc
        return out


# -- what a stored case must look like ------------------------------------------------------
# The same shape twice: in Python for listing and showing cases (naming what is wrong), in SQL for
# recall (which SQLite aggregates without handing every row to Python).  Either way a case is
# usable only whole.  tests/unit/test_caselibrary.py checks that both skip the same cases.


def _kind(value: Any) -> str:
    return {dict: "a mapping", list: "a list", str: "a string", bool: "a boolean",
            type(None): "null", int: "a number", float: "a number"}.get(type(value),
                                                                       type(value).__name__)


def _object(value: Any, what: str) -> dict[str, Any]:
    if not isinstance(value, dict):
        raise ValueError(f"its {what} is {_kind(value)}, not a mapping")
    return value


def _strings(value: Any, what: str) -> list[str]:
    if not isinstance(value, list) or not all(isinstance(v, str) for v in value):
        raise ValueError(f"its {what} is {_kind(value)}, not a list of strings")
    return value


def _json_of(text: Any, what: str) -> Any:
    if not isinstance(text, str):
        raise ValueError(f"its {what} is {_kind(text) if text is not None else 'NULL'}, "
                         "not JSON text")
    try:
        return json.loads(text, parse_constant=_no_constant)
    except (ValueError, RecursionError) as exc:
        raise ValueError(f"its {what} is not valid JSON ({exc})") from None


def _no_constant(name: str) -> Any:
    raise ValueError(f"{name} is not JSON")


def _stored_case(row: Sequence[Any]) -> StoredCase:
    """A row as a StoredCase; ValueError naming the first field of the wrong shape."""
    case_id, created, knowledge, percept, signature_text, causes_text, schemes_text, action, \
        plan_text, belief_text, success = row
    if isinstance(created, bool) or not isinstance(created, (int, float)) \
            or not math.isfinite(created):
        raise ValueError(f"its creation time is {created!r}, not a finite number")
    for what, value in (("knowledge base", knowledge), ("percept", percept), ("action", action)):
        if not isinstance(value, str):
            raise ValueError(f"its {what} is {_kind(value)}, not a string")
    if success not in (0, 1) or isinstance(success, float):
        raise ValueError(f"its success flag is {success!r}, not 0 or 1")
    signature = _object(_json_of(signature_text, "signature"), "signature")
    if not isinstance(signature.get("plan"), str):
        raise ValueError("its signature's plan is not a string")
    _strings(signature.get("kinds"), "signature's failure kinds")
    _strings(signature.get("suspects"), "signature's suspects")
    environment = _object(signature.get("environment"), "signature's environment")
    if not all(isinstance(v, str) for v in environment.values()):
        raise ValueError("its signature's environment has a state that is not a string")
    causes = _json_of(causes_text, "causes")
    if not isinstance(causes, list):
        raise ValueError(f"its causes are {_kind(causes)}, not a list")
    for cause in causes:
        _object(cause, "cause")
        if not isinstance(cause.get("type"), str):
            raise ValueError("a cause's type is not a string")
        _strings(cause.get("sensors"), "cause's sensors")
        if not isinstance(cause.get("precondition"), (str, type(None))):
            raise ValueError("a cause's pre-condition is neither a string nor null")
    schemes = _json_of(schemes_text, "schemes")
    if not isinstance(schemes, list) or not all(
            isinstance(s, list) and len(s) == 2 and all(isinstance(x, str) for x in s)
            for s in schemes):
        raise ValueError(f"its schemes are {_kind(schemes)}, not a list of [cause, scheme] pairs")
    plan = _object(_json_of(plan_text, "plan"), "plan") if plan_text is not None else None
    belief = (_object(_json_of(belief_text, "belief"), "belief") if belief_text is not None
              else None)
    return StoredCase(id=case_id, created=created, knowledge=knowledge, percept=percept,
                      signature=signature, causes=causes,
                      schemes=[(s[0], s[1]) for s in schemes], action=action, plan=plan,
                      belief=belief, success=bool(success))


def _is(column: str, kind: str) -> str:
    """SQL: ``column`` is JSON text of type ``kind`` (never an error on text that is not JSON)."""
    return (f"(CASE WHEN typeof({column}) = 'text' THEN CASE WHEN json_valid({column}) THEN "
            f"json_type({column}) = '{kind}' END END IS 1)")


def _every(column: str, path: str, alias: str, condition: str) -> str:
    """SQL: every element (``alias``) of the JSON array or object at ``path`` meets ``condition``."""
    return (f"NOT EXISTS (SELECT 1 FROM json_each({column}, '{path}') AS {alias} "
            f"WHERE NOT COALESCE({condition}, 0))")  # NULL (a key missing) is not a yes


def _sql_valid(c: str) -> str:
    """SQL: the case ``c`` has the shape _stored_case accepts."""
    sig, causes, schemes = f"{c}.signature_json", f"{c}.causes_json", f"{c}.schemes_json"
    plan, belief = f"{c}.plan_json", f"{c}.belief_json"
    cause = ("CASE WHEN e.type = 'object' THEN json_type(e.value, '$.type') = 'text' "
             "AND json_type(e.value, '$.sensors') = 'array' "
             "AND COALESCE(json_type(e.value, '$.precondition'), 'null') IN ('text', 'null') "
             f"AND {_every('e.value', '$.sensors', 'f', 'f.type = ' + repr('text'))} ELSE 0 END")
    pair = ("CASE WHEN e.type = 'array' THEN json_array_length(e.value) = 2 "
            "AND json_type(e.value, '$[0]') = 'text' AND json_type(e.value, '$[1]') = 'text' "
            "ELSE 0 END")
    text = "e.type = 'text'"
    return f"""COALESCE((
        typeof({c}.created) IN ('integer', 'real') AND abs({c}.created) <= 1.7976931348623157e308
        AND typeof({c}.knowledge) = 'text' AND typeof({c}.percept) = 'text'
        AND typeof({c}.action) = 'text' AND typeof({c}.success) = 'integer'
        AND {c}.success IN (0, 1)
        AND CASE WHEN {_is(sig, 'object')} THEN json_type({sig}, '$.plan') = 'text'
            AND json_type({sig}, '$.kinds') = 'array' AND json_type({sig}, '$.suspects') = 'array'
            AND json_type({sig}, '$.environment') = 'object'
            AND {_every(sig, '$.kinds', 'e', text)} AND {_every(sig, '$.suspects', 'e', text)}
            AND {_every(sig, '$.environment', 'e', text)} ELSE 0 END
        AND CASE WHEN {_is(causes, 'array')} THEN {_every(causes, '$', 'e', cause)} ELSE 0 END
        AND CASE WHEN {_is(schemes, 'array')} THEN {_every(schemes, '$', 'e', pair)} ELSE 0 END
        AND ({plan} IS NULL OR {_is(plan, 'object')})
        AND ({belief} IS NULL OR {_is(belief, 'object')})), 0)"""


#: The most recent cases of a signature, each with whether it is of the right shape (computed
#: once per case; parameters: knowledge, signature key, window).
_WINDOW = f"""
WITH w AS MATERIALIZED (
    SELECT c.id, c.success, c.causes_json, c.schemes_json, {_sql_valid('c')} AS ok FROM (
        SELECT * FROM cases WHERE knowledge = ? AND signature = ? ORDER BY id DESC LIMIT ?) AS c)"""
#: A walk over the window newest first, each item at its first place in the walk: the newest
#: case holding it, then its position in that case (so ORDER BY visits items as the walk does).
_PLACE = "MAX(w.id * 1048576 - e.key)"
#: Everything recall needs in one statement, as (what, a, b, c) rows: ("window", cases,
#: unreadable cases); ("scheme", cause key, scheme, success) newest first; ("cause", type,
#: pre-condition, first sensor) of successful cases, newest first (parameters: the window's,
#: then the limit on schemes and on causes).  json_each only sees cases of the right shape
#: (json_each(NULL) is empty; on text that is not JSON it would end the statement in an error).
_RECALL = f"""{_WINDOW}
SELECT 'window', COUNT(*), COALESCE(SUM(NOT ok), 0), NULL, 0 FROM w
UNION ALL SELECT * FROM (
    SELECT 'scheme', json_extract(e.value, '$[0]'), json_extract(e.value, '$[1]'), w.success,
           {_PLACE} FROM w, json_each(CASE WHEN w.ok THEN w.schemes_json END) AS e
    GROUP BY 2, 3, 4 ORDER BY 5 DESC LIMIT ?)
UNION ALL SELECT * FROM (
    SELECT 'cause', json_extract(e.value, '$.type'), json_extract(e.value, '$.precondition'),
           json_extract(e.value, '$.sensors[0]'), {_PLACE}
    FROM w, json_each(CASE WHEN w.ok AND w.success = 1 THEN w.causes_json END) AS e
    GROUP BY 2, 3, 4 ORDER BY 5 DESC LIMIT ?)
ORDER BY 1 DESC, 5 DESC"""
#: Repaired plans that went on fusing, newest first (parameters: knowledge, window, limit).
_PLANS = f"""
WITH w AS MATERIALIZED (
    SELECT c.id, c.plan_json, {_sql_valid('c')} AS ok FROM (
        SELECT * FROM cases WHERE knowledge = ? AND success = 1 AND plan_json IS NOT NULL
        ORDER BY id DESC LIMIT ?) AS c)
SELECT MAX(id), plan_json FROM w WHERE ok GROUP BY plan_json ORDER BY MAX(id) DESC LIMIT ?"""


def _normal(sql: str) -> str:
    """A CREATE statement as SQLite stores it in sqlite_master, whitespace collapsed."""
    return " ".join(sql.replace(" IF NOT EXISTS", "").split())


#: (type, name) → the SQL sfxeh creates it with.
_EXPECTED = {(statement.split()[1].lower(), statement.split()[5]): _normal(statement)
             for statement in (part.strip() for part in _SCHEMA.split(";")) if statement}


def _check_objects(path: Path, objects: Sequence[tuple[str, str, str | None]]) -> list[str]:
    """Refuse a file holding schema objects sfxeh does not create; the indexes it lacks.

    A trigger or a view runs its own SQL when our statements touch its table, and a table
    defined otherwise (a CHECK, a DEFAULT, a generated column) runs its expressions on insert:
    none of that may come with a file.
    """
    found = set()
    for kind, name, sql in objects:
        found.add((kind, name))
        if (kind, name) in _IMPLICIT:
            continue
        expected = _EXPECTED.get((kind, name))
        if expected is None:
            raise CaseLibraryError(
                f"{path} holds a {kind} {name!r} that sfxeh does not create; refusing to use "
                "the file (a case library holds only sfxeh's tables and indexes; the file is left "
                "as it is)")
        if _normal(sql or "") != expected:
            raise CaseLibraryError(
                f"{path}: its {kind} {name!r} is not defined the way sfxeh defines it; refusing "
                "to use the file (the file is left as it is)")
    missing = [key for key in _EXPECTED if key not in found]
    if any(kind == "table" for kind, _ in missing):
        raise CaseLibraryError(f"{path} lacks the case library's table(s) "
                               f"{', '.join(name for kind, name in missing if kind == 'table')}")
    return [f"CREATE INDEX IF NOT EXISTS {_EXPECTED[key][len('CREATE INDEX '):]}"
            for key in missing]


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
