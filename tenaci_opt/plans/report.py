"""Reports that go into a plan file: frozen dataclasses, written by `to_dict` and read back by
`from_dict`, their fields named as the file's keys."""

from __future__ import annotations

import typing
from dataclasses import fields, is_dataclass
from typing import Any, ClassVar, Self


def plain(value: Any) -> Any:
    """A report as JSON's types: dicts, lists and numbers."""
    if is_dataclass(value) and not isinstance(value, type):
        return value.to_dict()  # type: ignore[attr-defined]
    if isinstance(value, tuple | list):
        return [plain(item) for item in value]
    if isinstance(value, dict):
        return {key: plain(item) for key, item in value.items()}
    return value


class Report:
    """What every report can do: become a dict, and be read back from one."""

    OMITTED_WHEN_NONE: ClassVar[frozenset[str]] = frozenset()
    KEYS: ClassVar[dict[str, str]] = {}  # a field's key in the file, where it is not its name

    def to_dict(self) -> dict:
        return {self.KEYS.get(f.name, f.name): plain(getattr(self, f.name))
                for f in fields(self)  # type: ignore[arg-type]
                if not (f.name in self.OMITTED_WHEN_NONE and getattr(self, f.name) is None)}

    @classmethod
    def from_dict(cls, data: dict) -> Self:
        if not isinstance(data, dict):
            raise ValueError(f"{cls.__name__}: expected a table, got {data!r}")
        hints = _hints(cls)
        values = {}
        for f in fields(cls):  # type: ignore[arg-type]
            key = cls.KEYS.get(f.name, f.name)
            if key not in data:
                if f.name in cls.OMITTED_WHEN_NONE:
                    continue
                raise ValueError(f"{cls.__name__}: no {key!r}")
            values[f.name] = _read(hints[f.name], data[key])
        return cls(**values)


_HINTS: dict[type, dict[str, Any]] = {}


def _hints(cls: type) -> dict[str, Any]:
    if cls not in _HINTS:
        _HINTS[cls] = typing.get_type_hints(cls)
    return _HINTS[cls]


def _read(hint: Any, value: Any) -> Any:
    """`value` from JSON as the type `hint` says: reports and tuples rebuilt, the rest kept."""
    origin, arguments = typing.get_origin(hint), typing.get_args(hint)
    if origin is tuple:
        return tuple(_read(arguments[0], item) for item in value)
    if arguments and type(None) in arguments:  # X | None
        inner = [a for a in arguments if a is not type(None)]
        return None if value is None else _read(inner[0], value)
    if isinstance(hint, type) and issubclass(hint, Report):
        return hint.from_dict(value)
    return value
