"""Checks of numeric arguments at the boundary, with messages that say what is allowed."""

from __future__ import annotations

import numpy as np

from .errors import InvalidInputError


def finite_array(value, name: str, last_dim: int | None = None) -> np.ndarray:
    """`value` as a float64 array; its last axis must have `last_dim` entries if given.

    Raises InvalidInputError naming `name` on non-numeric input, a wrong last axis or any
    non-finite entry.
    """
    try:
        array = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise InvalidInputError(f"{name} must be numeric, got {value!r}") from exc
    if last_dim is not None and (array.ndim == 0 or array.shape[-1] != last_dim):
        raise InvalidInputError(
            f"{name} must have shape (..., {last_dim}), got shape {array.shape}"
        )
    if not np.all(np.isfinite(array)):
        bad = np.argwhere(~np.isfinite(array))[0]
        raise InvalidInputError(
            f"{name} must be finite; entry {tuple(int(i) for i in bad)} is {array[tuple(bad)]!r}"
        )
    return array


def positive_float(value, name: str) -> float:
    """A finite float > 0."""
    try:
        number = float(value)
    except (TypeError, ValueError) as exc:
        raise InvalidInputError(f"{name} must be a positive number, got {value!r}") from exc
    if not np.isfinite(number) or number <= 0:
        raise InvalidInputError(f"{name} must be a positive finite number, got {value!r}")
    return number


def require_increasing(t: np.ndarray, what: str) -> None:
    """InvalidInputError naming the first place where the times t (n,) do not increase."""
    steps = np.diff(t)
    if np.any(steps <= 0):
        k = int(np.flatnonzero(steps <= 0)[0])
        raise InvalidInputError(
            f"{what} must increase: t[{k + 1}] = {t[k + 1]} after t[{k}] = {t[k]}")
