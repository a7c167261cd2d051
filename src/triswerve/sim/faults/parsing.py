"""Faults from text: the kind registry, and each field's value from TOML or from the
CLI's ``--fault NAME[:FIELD=VALUE,...]``.

Each field is parsed by the parser of its declared type (``float``, ``int``, ``bool``
or ``float | None``, resolved with :func:`typing.get_type_hints`); a field of any other
type is refused when its class is registered.
"""

from __future__ import annotations

import typing
from collections.abc import Callable, Mapping
from dataclasses import fields, is_dataclass

from triswerve.errors import ConfigError
from triswerve.sim.faults.types import BUILTIN_FAULTS, Fault
from triswerve.sim.safety import SafetyStop
from triswerve.tables import parse_number
from triswerve.validation import number

FieldValue = float | int | bool | str | None
"""A field value as TOML or the CLI gives it."""
FieldParser = Callable[[FieldValue, str], float | int | bool | None]


def parse_float(value: FieldValue, where: str) -> float:
    """A finite number (a TOML number or its text; no underscores, as in every table)."""
    if isinstance(value, str):
        text = value.strip()
        try:
            value = parse_number(text)
        except ValueError:
            raise ConfigError(f"{where}: expected a number, got {text!r}") from None
    return number(value, where)


def parse_int(value: FieldValue, where: str) -> int:
    """An integer (a TOML integer or its text; no underscores)."""
    if isinstance(value, str):
        text = value.strip()
        try:
            if "_" in text:
                raise ValueError(text)
            value = int(text)
        except ValueError:
            raise ConfigError(f"{where}: expected an integer, got {text!r}") from None
    if not isinstance(value, int) or isinstance(value, bool):
        raise ConfigError(f"{where}: expected an integer, got {value!r}")
    return value


_TRUE = ("true", "yes", "on", "1")
_FALSE = ("false", "no", "off", "0")


def parse_bool(value: FieldValue, where: str) -> bool:
    """A TOML boolean, 1 / 0, or the text ``true``/``false`` (``yes``/``no``,
    ``on``/``off``, ``1``/``0``)."""
    if isinstance(value, bool):
        return value
    if isinstance(value, int) and value in (0, 1):
        return bool(value)
    if isinstance(value, str) and value.strip().lower() in _TRUE + _FALSE:
        return value.strip().lower() in _TRUE
    raise ConfigError(f"{where}: expected true or false, got {value!r}")


def parse_optional_float(value: FieldValue, where: str) -> float | None:
    """A finite number, or None from ``none``, ``hold`` or an empty text."""
    if value is None or (isinstance(value, str)
                         and value.strip().lower() in ("none", "hold", "")):
        return None
    return parse_float(value, where)


PARSERS: dict[object, FieldParser] = {
    float: parse_float,
    int: parse_int,
    bool: parse_bool,
    float | None: parse_optional_float,
}
"""Field type -> parser."""


def field_parsers(cls: type) -> dict[str, FieldParser]:
    """The parser of each field of the dataclass ``cls``.

    Raises
    ------
    TypeError
        ``cls`` is not a dataclass, or a field has a type without a parser.
    """
    if not is_dataclass(cls):
        raise TypeError(f"{cls.__name__}: a fault kind must be a dataclass")
    hints = typing.get_type_hints(cls)
    out: dict[str, FieldParser] = {}
    for f in fields(cls):
        parser = PARSERS.get(hints[f.name])
        if parser is None:
            raise TypeError(f"{cls.__name__}.{f.name}: no parser for type {hints[f.name]}; "
                            "use float, int, bool or float | None")
        out[f.name] = parser
    return out


FAULT_TYPES: dict[str, type[Fault]] = {}
"""Fault name -> class: the kinds ``[faults]`` tables and ``--fault`` can name."""
_FIELD_PARSERS: dict[str, dict[str, FieldParser]] = {}


def register_fault(cls: type[Fault]) -> type[Fault]:
    """Make the dataclass ``cls`` (a :class:`Fault`, usually a
    :class:`~triswerve.sim.faults.types.PlantFault`) nameable in ``[faults.<kind>]`` and
    ``--fault <kind>``.  Usable as a class decorator.

    Raises
    ------
    ConfigError
        ``cls.kind`` is already registered to another class.
    TypeError
        ``cls`` is not a dataclass or has a field of a type without a parser.
    """
    known = FAULT_TYPES.get(cls.kind)
    if known is not None and known is not cls:
        raise ConfigError(f"fault kind '{cls.kind}' is already registered to {known.__name__}")
    _FIELD_PARSERS[cls.kind] = field_parsers(cls)
    FAULT_TYPES[cls.kind] = cls
    return cls


for _cls in (*BUILTIN_FAULTS, SafetyStop):
    register_fault(_cls)


def make_fault(name: str, values: Mapping[str, FieldValue] | object,
               where: str | None = None) -> Fault:
    """Build and validate one fault from its name and field values.

    Raises
    ------
    ConfigError
        Unknown fault or field, or a value of the wrong type or range, naming
        ``<where>.<field>``.
    """
    where = where or f"faults.{name}"
    cls = FAULT_TYPES.get(name)
    if cls is None:
        raise ConfigError(f"{where}: unknown fault '{name}'; expected one of "
                          f"{', '.join(FAULT_TYPES)}")
    if not isinstance(values, Mapping):
        raise ConfigError(f"{where}: expected a table of fields, got {values!r}")
    parsers = _FIELD_PARSERS[name]
    kw = {}
    for key, v in values.items():
        if key not in parsers:
            raise ConfigError(f"{where}.{key}: unknown field; expected one of {sorted(parsers)}")
        kw[key] = parsers[key](v, f"{where}.{key}")
    fault = cls(**kw)
    fault.validate(where)
    return fault
