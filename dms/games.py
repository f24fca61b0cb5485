"""The repertoire of educational games Mini plays on the tablet (section 6.2: "The game is
selected randomly from the repertoire of games").

A game is a name and a list of multiple-choice questions; :func:`builtin_games` gives a small
repertoire of cognitive exercises (arithmetic, sequences, words, memory-style questions).
"""

from __future__ import annotations

import random
from dataclasses import dataclass


@dataclass(frozen=True)
class Question:
    text: str
    options: tuple[str, ...]
    correct: int

    def __post_init__(self) -> None:
        if len(self.options) < 2:
            raise ValueError(f"question {self.text!r} needs at least two options")
        if not 0 <= self.correct < len(self.options):
            raise ValueError(f"question {self.text!r}: correct index {self.correct} out of range")


@dataclass(frozen=True)
class Game:
    name: str
    questions: tuple[Question, ...]

    def __post_init__(self) -> None:
        if not self.questions:
            raise ValueError(f"game {self.name!r} has no questions")

    def pick(self, n: int, rng: random.Random) -> list[Question]:
        """``n`` questions in random order (cycling when the game has fewer)."""
        order = list(self.questions)
        rng.shuffle(order)
        return [order[i % len(order)] for i in range(n)]


def _arithmetic() -> Game:
    qs = []
    for a, b in ((2, 3), (4, 5), (7, 2), (6, 6), (9, 4), (8, 7), (3, 9), (5, 5)):
        right = a + b
        options = sorted({right, right + 1, right - 1, right + 2})
        qs.append(Question(f"How much is {a} + {b}?", tuple(str(o) for o in options), options.index(right)))
    return Game("arithmetic", tuple(qs))


def _multiple_choice(name: str, rows: tuple[tuple[str, tuple[str, ...], int], ...]) -> Game:
    """A game from ``(question, options, index of the right option)`` rows."""
    return Game(name, tuple(Question(text, options, correct) for text, options, correct in rows))


def _sequences() -> Game:
    return _multiple_choice(
        "sequences",
        (
            ("What comes next: 2, 4, 6, ...?", ("7", "8", "10"), 1),
            ("What comes next: 1, 3, 5, ...?", ("6", "7", "9"), 1),
            ("What comes next: 10, 20, 30, ...?", ("40", "35", "50"), 0),
            ("What comes next: Monday, Tuesday, ...?", ("Sunday", "Wednesday", "Friday"), 1),
            ("What comes next: A, C, E, ...?", ("F", "G", "H"), 1),
        ),
    )


def _words() -> Game:
    return _multiple_choice(
        "words",
        (
            ("Which one is a fruit?", ("Chair", "Apple", "Shoe"), 1),
            ("Which one is an animal?", ("Horse", "Table", "Cloud"), 0),
            ("Which word rhymes with 'cat'?", ("Dog", "Hat", "Sun"), 1),
            ("What is the opposite of 'hot'?", ("Warm", "Cold", "Red"), 1),
            ("Which one can fly?", ("Bird", "Fish", "Stone"), 0),
        ),
    )


def builtin_games() -> tuple[Game, ...]:
    return (_arithmetic(), _sequences(), _words())
