"""Value checks shared by the DMS's parameter dataclasses (one clear line naming what is wrong)."""

from __future__ import annotations

import math


def check_finite(name: str, value: float, *, minimum: float | None = None, strict: bool = False) -> None:
    """Raise ``ValueError`` naming ``name`` unless ``value`` is finite (and ``>=``/``>`` ``minimum``)."""
    if not math.isfinite(value):
        raise ValueError(f"{name} must be a finite number, got {value}")
    if minimum is not None and (value <= minimum if strict else value < minimum):
        raise ValueError(f"{name} must be {'>' if strict else '>='} {minimum}, got {value}")
