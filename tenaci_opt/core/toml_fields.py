"""Reading user TOML files field by field, with errors that name the file and the field."""

from __future__ import annotations

import math
import tomllib
from pathlib import Path
from typing import Any, NoReturn

from .errors import ConfigFileError


class TomlTable:
    """A table of a TOML file with its path and dotted location, for precise messages."""

    def __init__(self, data: dict, path: Path, where: str, error: type[ConfigFileError]):
        self.data = data
        self.path = path
        self.where = where
        self.error = error

    @classmethod
    def load(cls, path: str | Path, error: type[ConfigFileError]) -> TomlTable:
        path = Path(path)
        try:
            text = path.read_text(encoding="utf-8")
        except OSError as exc:
            raise error(path, None, f"cannot read the file ({exc.strerror})") from None
        try:
            data = tomllib.loads(text)
        except tomllib.TOMLDecodeError as exc:
            raise error(path, None, f"not valid TOML: {exc}") from None
        return cls(data, path, "", error)

    def field_name(self, key: str) -> str:
        return f"{self.where}.{key}" if self.where else key

    def fail(self, key: str | None, message: str) -> NoReturn:
        raise self.error(self.path, self.field_name(key) if key else (self.where or None), message)

    def only(self, *allowed: str) -> None:
        """Reject keys not in `allowed`, listing the allowed ones."""
        unknown = sorted(set(self.data) - set(allowed))
        if unknown:
            self.fail(unknown[0], f"unknown key; allowed keys here: {sorted(allowed)}")

    def has(self, key: str) -> bool:
        return key in self.data

    def table(self, key: str, required: bool = False) -> TomlTable | None:
        if key not in self.data:
            if required:
                self.fail(key, "missing table")
            return None
        value = self.data[key]
        if not isinstance(value, dict):
            self.fail(key, f"must be a table, got {value!r}")
        return TomlTable(value, self.path, self.field_name(key), self.error)

    def tables(self, key: str) -> list[TomlTable]:
        """An array of tables ([[key]]); empty if absent."""
        value = self.data.get(key, [])
        if not isinstance(value, list) or not all(isinstance(v, dict) for v in value):
            self.fail(key, f"must be an array of tables ([[{key}]]), got {value!r}")
        return [
            TomlTable(v, self.path, f"{self.field_name(key)}[{i}]", self.error)
            for i, v in enumerate(value)
        ]

    def _get(self, key: str, default: Any, required: bool) -> Any:
        if key not in self.data:
            if required:
                self.fail(key, "missing")
            return default
        return self.data[key]

    def number(
        self,
        key: str,
        default: float | None = None,
        required: bool = False,
        low: float | None = None,
        high: float | None = None,
    ) -> float:
        value = self._get(key, default, required)
        if (
            isinstance(value, bool)
            or not isinstance(value, int | float)
            or not math.isfinite(value)
        ):
            self.fail(key, f"must be a finite number, got {value!r}")
        if (low is not None and value < low) or (high is not None and value > high):
            allowed = (f"{low}..{high}" if low is not None and high is not None
                       else f"at least {low}" if low is not None else f"at most {high}")
            self.fail(key, f"value {value!r} is outside the allowed range ({allowed})")
        return float(value)

    def vector(self, key: str, length: int, default=None, required: bool = False) -> tuple:
        value = self._get(key, default, required)
        if (
            not isinstance(value, list | tuple)
            or len(value) != length
            or any(isinstance(v, bool) or not isinstance(v, int | float) for v in value)
            or not all(math.isfinite(v) for v in value)
        ):
            self.fail(key, f"must be a list of {length} finite numbers, got {value!r}")
        return tuple(float(v) for v in value)

    def number_or_vector(self, key: str, length: int, default) -> tuple:
        value = self.data.get(key, default)
        if isinstance(value, int | float) and not isinstance(value, bool):
            return (self.number(key, default=default),) * length
        return self.vector(key, length, default=default)

    def string(
        self,
        key: str,
        default: str | None = None,
        required: bool = False,
        choices: tuple[str, ...] | None = None,
    ) -> str:
        value = self._get(key, default, required)
        if not isinstance(value, str):
            self.fail(key, f"must be a string, got {value!r}")
        if choices is not None and value not in choices:
            self.fail(key, f"unknown value {value!r}; allowed: {list(choices)}")
        return value

    def boolean(self, key: str, default: bool) -> bool:
        value = self._get(key, default, False)
        if not isinstance(value, bool):
            self.fail(key, f"must be true or false, got {value!r}")
        return value

    def integers(self, key: str, length: int, default) -> tuple[int, ...]:
        value = self._get(key, default, False)
        if (
            not isinstance(value, list | tuple)
            or len(value) != length
            or any(isinstance(v, bool) or not isinstance(v, int) for v in value)
        ):
            self.fail(key, f"must be a list of {length} integers, got {value!r}")
        return tuple(value)

    def integer(self, key: str, default: int) -> int:
        value = self._get(key, default, False)
        if isinstance(value, bool) or not isinstance(value, int):
            self.fail(key, f"must be an integer, got {value!r}")
        return value
