"""What every command shares to read its arguments: the user-error type (one line on
stderr, exit status 2, raised by a command and caught by :mod:`verification.cli`) and the
parsers of numbers, lists of numbers and whole numbers, each refusing bad text with that
error. Imported by :mod:`verification.commands` and :mod:`verification.cli`; it imports
neither, so the command line and its commands import downwards only."""
from __future__ import annotations

import math

__all__ = ["UsageError", "parse_floats", "parse_number", "parse_integer"]


class UsageError(ValueError):
    """Bad input from the user: reported as one line, exit status 2."""


def _number(text: str) -> float:
    """A number, or a ratio of two as physicists write an adiabatic index (``5/3``: the
    double nearest 5/3, as Python's ``5 / 3``); ValueError otherwise."""
    top, slash, bottom = text.partition("/")
    if not slash:
        return float(text)
    q = float(bottom)
    if q == 0:
        raise ValueError("division by zero")
    return float(top) / q


def parse_floats(text: str, name: str, count: int | None = None) -> list[float]:
    """Parse ``"1,0,1"`` into finite floats (each may be a ratio, ``5/3``); ``count`` fixes
    how many are required."""
    what = "a number" if count == 1 else "comma-separated numbers"
    try:
        values = [_number(v) for v in str(text).split(",") if v.strip() != ""]
    except ValueError:
        raise UsageError(f"{name}: expected {what}, got {text!r}") from None
    if count is not None and len(values) != count:
        raise UsageError(f"{name}: expected {what if count == 1 else f'{count} comma-separated numbers'}, got {text!r}")
    if not values:
        raise UsageError(f"{name}: expected at least one number, got {text!r}")
    if not all(math.isfinite(v) for v in values):
        raise UsageError(f"{name} must be {'a finite number' if count == 1 else 'finite numbers'}, got {text!r}")
    return values


def parse_number(text, name: str, *, positive: bool = False, non_negative: bool = False) -> float | None:
    """One finite number (None stays None); ``positive``/``non_negative`` bound it."""
    if text is None:
        return None
    v = parse_floats(text, name, 1)[0]
    if positive and not v > 0:
        raise UsageError(f"{name} must be positive, got {text!r}")
    if non_negative and not v >= 0:
        raise UsageError(f"{name} must not be negative, got {text!r}")
    return v


def parse_integer(text, name: str, lo: int, hi: int) -> int | None:
    """A whole number in ``[lo, hi]`` (None stays None)."""
    if text is None:
        return None
    try:
        v = int(str(text))
    except ValueError:
        raise UsageError(f"{name}: expected a whole number, got {text!r}") from None
    if not lo <= v <= hi:
        raise UsageError(f"{name} must be between {lo} and {hi}, got {v}")
    return v
