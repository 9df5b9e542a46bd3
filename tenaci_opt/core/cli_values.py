"""The command line's argument types: each turns one argument's text into its value, or
says what is wrong with it (argparse then names the option)."""

from __future__ import annotations

import argparse
import math


def number(text: str, allow_zero: bool) -> float:
    """A finite command-line number, > 0 (or >= 0 with allow_zero)."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
    low_ok = value >= 0 if allow_zero else value > 0
    if not (low_ok and math.isfinite(value)):
        raise argparse.ArgumentTypeError(
            f"{text!r} must be a number {'>= 0' if allow_zero else 'above 0'}")
    return value


def positive(text: str) -> float:
    return number(text, allow_zero=False)


def non_negative(text: str) -> float:
    return number(text, allow_zero=True)


def _integer(text: str) -> int:
    try:
        return int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a whole number") from None


def whole(text: str) -> int:
    """A whole number, 1 or more."""
    value = _integer(text)
    if value < 1:
        raise argparse.ArgumentTypeError(f"{text!r} must be 1 or more")
    return value


def whole_within(text: str, low: int, high: int, what: str) -> int:
    """A whole number from `low` to `high` (of `what`, for the message)."""
    value = _integer(text)
    if not low <= value <= high:
        raise argparse.ArgumentTypeError(f"{text!r}: allowed {low} to {high} {what}")
    return value


def band_samples(text: str) -> int:
    """Parameter sets of the servo model's band: 2 to 200."""
    return whole_within(text, 2, 200, "parameter sets")


def grip_width(text: str) -> float | tuple[float, ...] | None:
    """A width in m (more than 0, under 0.08), a comma-separated list of them, or 'none'."""
    if text.strip().lower() == "none":
        return None
    widths = [positive(part) for part in text.split(",")]
    for value in widths:
        if value >= 0.08:
            raise argparse.ArgumentTypeError(f"{value!r} m: the fingers open to under 0.08 m")
    return widths[0] if len(widths) == 1 else tuple(widths)


def baud(text: str) -> int:
    try:
        return int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a whole number of Bd") from None
