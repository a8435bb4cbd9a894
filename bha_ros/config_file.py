"""Reading the project's YAML configuration files with errors a user can act on.

Every physical value in a config file is written as a mapping with its unit and source::

    youngs_modulus: {value: 155000.0, unit: Pa, source: "Behl et al. 2012, Table 1"}

The reader checks the unit string against the one the code expects (no silent unit
conversion), that the value is finite and within the allowed range, and that no unknown
key is present (a mistyped key is an error, not a silently used default).
"""
from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from bha_ros.errors import BhaError, closest_name


class ConfigError(BhaError):
    """A config file is missing, unreadable, or holds a value that is not allowed.

    The message names the file, the key (dotted path) and what is allowed, on one line.
    """

    def __init__(self, path: str | Path, key: str | None, message: str) -> None:
        self.path = str(path)
        self.key = key
        self.reason = message
        where = f"{self.path}: {key}" if key else self.path
        super().__init__(f"{where}: {message}")


def read_yaml(path: str | Path) -> Any:
    """Parse a YAML file (UTF-8) and return whatever its top level holds.

    Raises:
        ConfigError: the file does not exist, cannot be read, is not UTF-8 or not valid YAML.
    """
    p = Path(path)
    if not p.is_file():
        raise ConfigError(p, None, "no such file")
    try:
        raw = p.read_bytes()
    except OSError as exc:
        raise ConfigError(p, None, f"cannot read: {exc.strerror}") from None
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        line = raw[:exc.start].count(b"\n") + 1
        raise ConfigError(p, None, f"not UTF-8 text (byte 0x{raw[exc.start]:02x} on line {line}); "
                                   "save it as UTF-8") from None
    try:
        return yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise ConfigError(p, None, f"invalid YAML{yaml_location(exc)}: {yaml_problem(exc)}") from None


def load_yaml(path: str | Path) -> dict[str, Any]:
    """Load a YAML file whose top level is a mapping.

    Raises:
        ConfigError: as `read_yaml`, or the top level is not a mapping.
    """
    data = read_yaml(path)
    if not isinstance(data, dict):
        raise ConfigError(path, None, "top level must be a mapping of keys to values")
    return data


def yaml_location(exc: yaml.YAMLError) -> str:
    """" at line L, column C" of a YAML error, or "" when it has no position."""
    mark = getattr(exc, "problem_mark", None)
    return f" at line {mark.line + 1}, column {mark.column + 1}" if mark else ""


def yaml_problem(exc: yaml.YAMLError) -> str:
    """What a YAML error says is wrong, in one line."""
    return getattr(exc, "problem", None) or str(exc).splitlines()[0]


class Section:
    """A mapping inside a config file that remembers where it came from.

    Keys are consumed as they are read; `finish()` then reports any key left over as
    unknown, so a typo never silently falls back to a default.
    """

    def __init__(self, path: str | Path, key: str, data: Any) -> None:
        if not isinstance(data, Mapping):
            raise ConfigError(path, key or None, f"must be a mapping, got {_describe(data)}")
        self.path = str(path)
        self.key = key
        self._data = dict(data)
        self._used: set[str] = set()

    @classmethod
    def from_file(cls, path: str | Path) -> Section:
        return cls(path, "", load_yaml(path))

    def _full(self, name: str) -> str:
        return f"{self.key}.{name}" if self.key else name

    def error(self, name: str | None, message: str) -> ConfigError:
        return ConfigError(self.path, self._full(name) if name else (self.key or None), message)

    def raw(self, name: str, default: Any = ..., ) -> Any:
        if name not in self._data:
            if default is ...:
                raise self.error(name, "missing key")
            return default
        self._used.add(name)
        return self._data[name]

    def section(self, name: str) -> Section:
        return Section(self.path, self._full(name), self.raw(name))

    def string(self, name: str, allowed: Iterable[str] | None = None, default: Any = ...) -> str:
        value = self.raw(name, default)
        if not isinstance(value, str):
            raise self.error(name, f"must be a string, got {_describe(value)}")
        if allowed is not None:
            allowed = list(allowed)
            if value not in allowed:
                raise self.error(name, f"{value!r} is not allowed; allowed: {', '.join(allowed)}")
        return value

    def integer(self, name: str, minimum: int | None = None, maximum: int | None = None,
                default: Any = ...) -> int:
        value = self.raw(name, default)
        if isinstance(value, bool) or not isinstance(value, int):
            raise self.error(name, f"must be an integer, got {_describe(value)}")
        _check_range(self, name, value, minimum, maximum, unit="")
        return value

    def boolean(self, name: str, default: Any = ...) -> bool:
        value = self.raw(name, default)
        if not isinstance(value, bool):
            raise self.error(name, f"must be true or false, got {_describe(value)}")
        return value

    def quantity(self, name: str, unit: str, *, minimum: float | None = None,
                 maximum: float | None = None, exclusive_minimum: bool = False,
                 length: int | None = None, default: Any = ...) -> Any:
        """Read ``{value, unit, source}`` and return the value as float or float array.

        Args:
            name: key in this section.
            unit: the unit the code expects, compared literally with the file's ``unit``.
            minimum, maximum: allowed range (inclusive unless ``exclusive_minimum``).
            length: if given, the value must be a list of that many numbers (returns an array).
            default: returned (as given) when the key is absent; absent and no default is an error.
        """
        if name not in self._data and default is not ...:
            self._used.add(name)
            return default
        entry = self.section(name)
        value = entry.raw("value")
        file_unit = entry.string("unit")
        entry.string("source")
        entry.finish()
        full = self._full(name)
        if file_unit != unit:
            raise ConfigError(self.path, f"{full}.unit", f"is {file_unit!r}; this value must be given in {unit!r}")
        if length is None:
            numbers = [_as_number(self.path, f"{full}.value", value)]
        else:
            if not isinstance(value, list) or len(value) != length:
                raise ConfigError(self.path, f"{full}.value",
                                  f"must be a list of {length} numbers, got {_describe(value)}")
            numbers = [_as_number(self.path, f"{full}.value[{i}]", v) for i, v in enumerate(value)]
        for i, v in enumerate(numbers):
            key = f"{full}.value" if length is None else f"{full}.value[{i}]"
            bad = None
            if minimum is not None and (v < minimum or (exclusive_minimum and v == minimum)):
                bad = f"must be {'>' if exclusive_minimum else '>='} {minimum:g} {unit}"
            if maximum is not None and v > maximum:
                bad = f"must be <= {maximum:g} {unit}"
            if bad:
                raise ConfigError(self.path, key, f"{v:g} not allowed: {bad}")
        return numbers[0] if length is None else np.asarray(numbers, dtype=float)

    def finish(self) -> None:
        """Raise for any key that was present but never read (a typo or an unsupported option)."""
        unknown = sorted(set(self._data) - self._used)
        if unknown:
            known = sorted(self._used)
            guess = closest_name(unknown[0], known)
            hint = f" (did you mean {guess!r}?)" if guess else ""
            hint += f"; known here: {', '.join(known)}" if known else ""
            raise self.error(unknown[0], f"unknown key{hint}")


def _as_number(path: str, key: str, value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ConfigError(path, key, f"must be a number, got {_describe(value)}")
    v = float(value)
    if not math.isfinite(v):
        raise ConfigError(path, key, f"must be finite, got {value}")
    return v


def _check_range(sec: Section, name: str, value: float, minimum: float | None,
                 maximum: float | None, unit: str) -> None:
    if minimum is not None and value < minimum:
        raise sec.error(name, f"{value} not allowed: must be >= {minimum}{unit}")
    if maximum is not None and value > maximum:
        raise sec.error(name, f"{value} not allowed: must be <= {maximum}{unit}")


def _describe(value: Any) -> str:
    if value is None:
        return "nothing (null)"
    text = repr(value)
    if len(text) > 40:
        text = text[:37] + "..."
    return f"{type(value).__name__} {text}"
