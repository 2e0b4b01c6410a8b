"""Frozen dataclasses from TOML tables: unknown keys are errors, numbers take the field's kind."""
from __future__ import annotations

import dataclasses
import numbers
import tomllib
from pathlib import Path

from sim.errors import ConfigError


MAX_TOML_BYTES = 1_000_000  # a configuration is a few hundred bytes


def read_toml(path: str | Path) -> dict:
    """The TOML file at path as a dict; a file that cannot be read or parsed is a ConfigError."""
    path = Path(path)
    try:
        with open(path, "rb") as f:
            data = f.read(MAX_TOML_BYTES + 1)  # not the whole of /dev/zero
        if len(data) > MAX_TOML_BYTES:
            raise ConfigError(f"{path} is longer than {MAX_TOML_BYTES:,} bytes: not a configuration file")
        text = data.decode("utf-8")
    except OSError as exc:
        raise ConfigError(f"cannot read {path}: {exc.strerror}") from None
    except UnicodeDecodeError as exc:
        raise ConfigError(f"{path} is not a UTF-8 text file (byte {exc.start})") from None
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{path} is not valid TOML: {exc}") from None


def plain_numbers(obj) -> None:
    """Turn a frozen dataclass's numpy scalars (np.int64 taken from an array, np.float32) into
    Python's int and float, in place, so that its validation treats them like any number."""
    for f in dataclasses.fields(obj):
        value = getattr(obj, f.name)
        if isinstance(value, numbers.Number) and not isinstance(value, (bool, int, float)):
            if isinstance(value, numbers.Integral):
                object.__setattr__(obj, f.name, int(value))
            elif isinstance(value, numbers.Real):
                object.__setattr__(obj, f.name, float(value))


def from_table(cls, data, where: str):
    """cls(**data) after checking the keys; an integral float fills an int field (TOML writes
    512.0 for 512 easily) and an int fills a float field. Validation is cls's own."""
    if not isinstance(data, dict):
        raise ConfigError(f"{where} must be a table")
    fields = {f.name: f for f in dataclasses.fields(cls)}
    unknown = sorted(set(data) - set(fields))
    if unknown:
        raise ConfigError(f"unknown key {unknown[0]!r} in {where} (known: {', '.join(sorted(fields))})")
    values = {}
    for name, value in data.items():
        default = fields[name].default
        if isinstance(default, bool) or isinstance(value, bool):
            pass
        elif isinstance(default, int) and isinstance(value, float) and value.is_integer():
            value = int(value)
        elif isinstance(default, float) and isinstance(value, int):
            value = float(value)
        values[name] = value
    try:
        return cls(**values)
    except ConfigError:
        raise
    except (TypeError, ValueError) as exc:
        raise ConfigError(f"{where}: {exc}") from None
    except ArithmeticError as exc:  # a value so extreme that a derived quantity under- or overflows
        raise ConfigError(f"{where}: a value is out of range ({exc})") from None
