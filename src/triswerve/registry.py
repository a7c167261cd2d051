"""The one rule of the name registries (plants, QP backends): a name is added once,
and replaced only when asked."""

from __future__ import annotations

from typing import TypeVar

from triswerve.errors import ConfigError

T = TypeVar("T")


def register(table: dict[str, T], what: str, name: str, entry: T, *, replace: bool) -> None:
    """Add ``name -> entry`` to ``table`` (``what``: the kind of thing, for messages).

    Raises
    ------
    ConfigError
        ``name`` is empty, or already in ``table`` and ``replace`` is False.
    """
    if not name or not name.strip():
        raise ConfigError(f"{what} name: expected a non-empty name")
    if name in table and not replace:
        raise ConfigError(f"{what} '{name}' is already registered; pass replace=True")
    table[name] = entry
