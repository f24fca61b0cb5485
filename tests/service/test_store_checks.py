"""A learning database that is checked, not trusted; a busy database never stops the loop."""

from __future__ import annotations

import sqlite3
from pathlib import Path

import pytest

from dms.params import DmsParams
from dms.policy import PolicyBook
from dms.service.keeper import LearningKeeper
from dms.store import PolicyStore, StoreBusyError, StoreError
from mini_hw.cli import main
from mini_hw.clock import SimulatedClock


def _saved(db: Path) -> None:
    book = PolicyBook(DmsParams())
    book.get("ana").decisions = 3
    book.get("ana").table.set("social", "near", "play_game", 4.0, 2)
    with PolicyStore(db) as store:
        store.save(book)


@pytest.mark.parametrize(
    ("sql", "expected"),
    [
        ("UPDATE learning_state SET phase_elapsed_s = -5", "phase_elapsed_s must be >= 0"),
        ("UPDATE learning_state SET phase_elapsed_s = 9e999", "phase_elapsed_s must be a finite number"),
        ("UPDATE learning_state SET decisions = 'many'", "decisions must be a whole number"),
        ("UPDATE learning_state SET phase = 'nap'", "no phase 'nap'"),
        ("UPDATE q_values SET visits = -1 WHERE action = 'play_game'", "visits must be a whole number >= 0"),
        ("UPDATE q_values SET visits = 'x1' WHERE action = 'play_game'", "visits must be a whole number"),
        ("UPDATE q_values SET q = 'abc' WHERE action = 'play_game'", "q must be a finite number"),
        ("UPDATE meta SET value = 'one' WHERE key = 'schema_version'", "schema_version 'one'"),
    ],
)
def test_impossible_values_are_refused_naming_the_file(tmp_path: Path, sql: str, expected: str) -> None:
    db = tmp_path / "learn.sqlite"
    _saved(db)
    with sqlite3.connect(db) as raw:
        raw.execute(sql)
    with pytest.raises(StoreError, match=expected) as info, PolicyStore(db) as store:
        store.load_book(DmsParams())
    assert str(info.value).startswith(str(db))
    assert "invalid literal" not in str(info.value)


def test_wrong_columns_are_refused_and_the_file_is_left_alone(tmp_path: Path) -> None:
    db = tmp_path / "other.sqlite"
    with sqlite3.connect(db) as raw:
        raw.execute("CREATE TABLE q_values (user TEXT, value REAL)")
    with pytest.raises(StoreError, match=r"other.sqlite: table 'q_values' has columns \(user, value\)"):
        PolicyStore(db)
    with sqlite3.connect(db) as raw:
        tables = {r[0] for r in raw.execute("SELECT name FROM sqlite_master WHERE type = 'table'")}
    assert tables == {"q_values"}


def test_policy_show_opens_read_only_and_creates_nothing(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    db = tmp_path / "empty.sqlite"
    sqlite3.connect(db).close()  # an empty file: a database with no table
    assert main(["policy", "show", "--db", str(db)]) == 0
    assert "no user stored yet" in capsys.readouterr().out
    with sqlite3.connect(db) as raw:
        assert raw.execute("SELECT count(*) FROM sqlite_master").fetchone()[0] == 0
    _saved(tmp_path / "ok.sqlite")
    assert main(["policy", "show", "--db", str(tmp_path / "ok.sqlite"), "--q"]) == 0
    assert "visits 2" in capsys.readouterr().out
    with PolicyStore(tmp_path / "ok.sqlite", read_only=True) as store, pytest.raises(StoreError, match="read-only"):
        store.save(PolicyBook(DmsParams()))


def test_policy_show_on_a_broken_database_is_one_line(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    db = tmp_path / "bad.sqlite"
    _saved(db)
    with sqlite3.connect(db) as raw:
        raw.execute("UPDATE q_values SET visits = 'lots'")
    assert main(["policy", "show", "--db", str(db)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and str(db) in err and "visits" in err


def test_a_locked_database_is_retried_with_back_off_and_nothing_is_lost(tmp_path: Path) -> None:
    db = tmp_path / "busy.sqlite"
    clock = SimulatedClock()
    book = PolicyBook(DmsParams())
    with PolicyStore(db, busy_timeout_s=0.0) as store:
        keeper = LearningKeeper(store, book, clock, save_every_s=1e6, first_backoff_s=0.1, max_backoff_s=1.0)
        other = sqlite3.connect(db, isolation_level=None)
        other.execute("BEGIN EXCLUSIVE")  # another program holds the write lock
        book.get("ana").decisions = 1
        with pytest.raises(StoreBusyError, match="busy.sqlite: the database is locked"):
            store.save(book)
        keeper.mark("ana")
        waits = []
        for _ in range(6):
            assert not keeper.flush()
            waits.append(keeper._next_try - clock.now())
            clock.set(keeper._next_try)
        assert waits == pytest.approx([0.1, 0.2, 0.4, 0.8, 1.0, 1.0])
        book.get("ana").decisions = 2  # the loop went on deciding meanwhile
        keeper.mark("ana")
        other.execute("COMMIT")
        other.close()
        assert keeper.flush() and keeper.pending == 0
        assert keeper.busy_episodes == 1 and keeper.busy_retries == 6
    with PolicyStore(db) as store:
        assert store.load_book(DmsParams()).get("ana").decisions == 2
