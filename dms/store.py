"""Persistence of what the robot learned: Q-tables and learning state per user, in SQLite.

The database (stdlib :mod:`sqlite3`, WAL journal so a reader such as ``mini policy show`` never
blocks the running robot) holds, per user id, every Q value with its visit count, and the learning
state: which phase of the schedule the user is in, the time spent in it, and the number of
decisions. :meth:`PolicyStore.load` fills a :class:`~dms.policy.PolicyBook` at start, so learning
resumes after a restart where it stopped; :meth:`PolicyStore.save` writes it back in one
transaction (call it periodically and at shutdown).
"""

from __future__ import annotations

import sqlite3
from pathlib import Path
from types import TracebackType

from dms.learning import QTable
from dms.params import DmsParams
from dms.policy import PolicyBook, Schedule, UserLearning

SCHEMA_VERSION = 1

_SCHEMA = """
CREATE TABLE IF NOT EXISTS meta (key TEXT PRIMARY KEY, value TEXT NOT NULL);
CREATE TABLE IF NOT EXISTS q_values (
    user_id TEXT NOT NULL,
    motivation TEXT NOT NULL,
    position TEXT NOT NULL,
    action TEXT NOT NULL,
    q REAL NOT NULL,
    visits INTEGER NOT NULL DEFAULT 0,
    PRIMARY KEY (user_id, motivation, position, action)
);
CREATE TABLE IF NOT EXISTS learning_state (
    user_id TEXT PRIMARY KEY,
    phase TEXT NOT NULL,
    phase_elapsed_s REAL NOT NULL,
    decisions INTEGER NOT NULL
);
"""


class StoreError(ValueError):
    """The database cannot be used: unreadable, from a newer schema, or not matching the config."""

    def __init__(self, path: str, message: str) -> None:
        self.path = path
        self.message = message
        super().__init__(f"{path}: {message}")


class PolicyStore:
    """One SQLite file of per-user Q-tables and learning state."""

    def __init__(self, path: str | Path) -> None:
        self.path = str(path)
        try:
            self._db = sqlite3.connect(self.path)
            mode = self._db.execute("PRAGMA journal_mode=WAL").fetchone()
            self._db.execute("PRAGMA synchronous=NORMAL")
            self._db.executescript(_SCHEMA)
            row = self._db.execute("SELECT value FROM meta WHERE key = 'schema_version'").fetchone()
            if row is None:
                with self._db:
                    self._db.execute("INSERT INTO meta VALUES ('schema_version', ?)", (str(SCHEMA_VERSION),))
            elif int(row[0]) > SCHEMA_VERSION:
                raise StoreError(self.path, f"schema version {row[0]} is newer than this software's {SCHEMA_VERSION}")
        except sqlite3.DatabaseError as exc:
            raise StoreError(self.path, f"not a usable SQLite database: {exc}") from None
        self.journal_mode = str(mode[0]) if mode else "unknown"

    # -- reading ---------------------------------------------------------------------------------
    def users(self) -> list[str]:
        rows = self._db.execute(
            "SELECT user_id FROM learning_state UNION SELECT DISTINCT user_id FROM q_values ORDER BY 1"
        ).fetchall()
        return [r[0] for r in rows]

    def load_user(self, book: PolicyBook, user_id: str) -> UserLearning:
        """Replace ``book``'s entry for ``user_id`` with the stored one (fresh if none stored)."""
        params = book.params
        table = QTable(params.motivations, params.learning)
        for m, p, a, q, n in self._db.execute(
            "SELECT motivation, position, action, q, visits FROM q_values WHERE user_id = ?", (user_id,)
        ):
            try:
                table.set(m, p, a, float(q), int(n))
            except (KeyError, ValueError) as exc:
                raise StoreError(
                    self.path, f"user {user_id!r}: stored Q({m}, {p}, {a}) does not fit the configured model ({exc})"
                ) from None
        schedule = Schedule(tuple(params.phases))
        decisions = 0
        row = self._db.execute(
            "SELECT phase, phase_elapsed_s, decisions FROM learning_state WHERE user_id = ?", (user_id,)
        ).fetchone()
        if row is not None:
            try:
                schedule.seek(row[0])
            except KeyError as exc:
                raise StoreError(self.path, f"user {user_id!r}: {exc.args[0]}") from None
            schedule.elapsed_s = float(row[1])
            decisions = int(row[2])
        learning = UserLearning(user_id, table, schedule, decisions)
        book.users[user_id] = learning
        return learning

    def load(self, book: PolicyBook) -> list[str]:
        """Load every stored user into ``book``; returns their ids."""
        ids = self.users()
        for user_id in ids:
            self.load_user(book, user_id)
        return ids

    def load_book(self, params: DmsParams | None = None) -> PolicyBook:
        book = PolicyBook(params if params is not None else DmsParams())
        self.load(book)
        return book

    # -- writing ---------------------------------------------------------------------------------
    def save_user(self, learning: UserLearning) -> None:
        self.save_users([learning])

    def save_users(self, users: list[UserLearning]) -> None:
        with self._db:
            for learning in users:
                self._db.executemany(
                    "INSERT INTO q_values VALUES (?, ?, ?, ?, ?, ?) "
                    "ON CONFLICT(user_id, motivation, position, action) DO UPDATE SET q = excluded.q, "
                    "visits = excluded.visits",
                    [(learning.user_id, m, p, a, q, n) for m, p, a, q, n in learning.table.items()],
                )
                self._db.execute(
                    "INSERT INTO learning_state VALUES (?, ?, ?, ?) ON CONFLICT(user_id) DO UPDATE SET "
                    "phase = excluded.phase, phase_elapsed_s = excluded.phase_elapsed_s, "
                    "decisions = excluded.decisions",
                    (learning.user_id, learning.schedule.phase.name, learning.schedule.elapsed_s, learning.decisions),
                )

    def save(self, book: PolicyBook) -> None:
        """Write every user of ``book`` in one transaction."""
        self.save_users(list(book))

    def delete_user(self, user_id: str) -> None:
        with self._db:
            self._db.execute("DELETE FROM q_values WHERE user_id = ?", (user_id,))
            self._db.execute("DELETE FROM learning_state WHERE user_id = ?", (user_id,))

    def close(self) -> None:
        self._db.close()

    def __enter__(self) -> PolicyStore:
        return self

    def __exit__(
        self, exc_type: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None
    ) -> None:
        self.close()
