"""Mutations of valid input documents and tables, shared by the hypothesis test of the
loaders (tests/test_loader_mutations.py) and scripts/bad_inputs.py.

A document mutation replaces one leaf (a number or string anywhere, inside module
tables and arrays too) by a bad value, deletes it, or adds an unknown key next to it.
A table mutation replaces one cell by bad text, drops a cell, or repeats or swaps rows.
Each returns a description and whether the result is certainly nonsense (a non-finite
value, a string or bool where a number was, an unknown key, an underscore number): a
loader must never accept those.  Other mutations (0, -1, 1e30, 1e-320, a deleted key)
may be valid somewhere and are judged by the accepted object itself.
"""

from __future__ import annotations

import copy
import math
from typing import Any

import numpy as np

BAD_VALUES: list[tuple[Any, bool]] = [
    # +inf means "no limit" in a few settings (e.g. plant.max_wheel_speed), so only NaN
    # and -inf are certainly nonsense.
    (math.nan, True), (math.inf, False), (-math.inf, True), ("1.0", True), (True, True),
    ([], True), ({}, True), (-1.0, False), (0.0, False), (1e30, False), (1e-320, False),
    (-1e30, False),
]
BAD_CELLS: list[tuple[str, bool]] = [
    ("nan", True), ("inf", True), ("-inf", True), ("1e400", True), ("3_0", True),
    ("abc", True), ("", True), ("1e30", False), ("-1e30", False), ("0", False),
    ("1e-320", False), ("-1", False),
]


def _leaves(doc: Any, path: tuple[Any, ...] = ()) -> list[tuple[Any, ...]]:
    if isinstance(doc, dict):
        return [p for k, v in doc.items() for p in _leaves(v, (*path, k))]
    if isinstance(doc, list):
        return [p for i, v in enumerate(doc) for p in _leaves(v, (*path, i))]
    return [path]


def _get_parent(doc: Any, path: tuple[Any, ...]) -> Any:
    for key in path[:-1]:
        doc = doc[key]
    return doc


def mutate_document(doc: dict[str, Any], rng: np.random.Generator
                    ) -> tuple[dict[str, Any], str, bool]:
    """One mutation of a parsed TOML/JSON document: (document, description, nonsense)."""
    out = copy.deepcopy(doc)
    leaves = _leaves(out)
    path = leaves[int(rng.integers(len(leaves)))]
    parent = _get_parent(out, path)
    where = ".".join(str(p) for p in path)
    choice = int(rng.integers(len(BAD_VALUES) + 2))
    if choice == len(BAD_VALUES):
        if isinstance(parent, dict):
            parent["unknown_field"] = 1.0
            return out, f"{where}: unknown key beside it", True
        choice = 0
    if choice == len(BAD_VALUES) + 1:
        if isinstance(parent, dict):
            del parent[path[-1]]
            return out, f"{where}: deleted", False
        choice = 3
    value, nonsense = BAD_VALUES[choice]
    old = parent[path[-1]]
    if isinstance(old, str):  # a string for a string may be fine, anything else is not
        nonsense = not isinstance(value, str)
    if isinstance(old, bool):  # flags: only non-bool values are mistakes
        nonsense = not isinstance(value, bool)
    parent[path[-1]] = copy.deepcopy(value)
    return out, f"{where}: {old!r} -> {value!r}", nonsense


def mutate_table(text: str, rng: np.random.Generator) -> tuple[str, str, bool]:
    """One mutation of a numeric CSV's text (header kept): (text, description, nonsense)."""
    lines = text.splitlines()
    head, rows = lines[0], [ln.split(",") for ln in lines[1:]]
    r = int(rng.integers(len(rows)))
    kind = int(rng.integers(len(BAD_CELLS) + 3))
    if kind < len(BAD_CELLS):
        c = int(rng.integers(len(rows[r])))
        cell, nonsense = BAD_CELLS[kind]
        rows[r][c] = cell
        what = f"row {r}, column {c} -> {cell!r}"
    elif kind == len(BAD_CELLS):
        rows[r] = rows[r][:-1]
        what, nonsense = f"row {r}: a cell dropped", True
    elif kind == len(BAD_CELLS) + 1:
        rows.insert(r, list(rows[r]))
        what, nonsense = f"row {r} repeated", False
    else:
        s = min(r + 1, len(rows) - 1)
        rows[r], rows[s] = rows[s], rows[r]
        what, nonsense = f"rows {r} and {s} swapped", False
    return "\n".join([head, *(",".join(x) for x in rows)]) + "\n", what, nonsense
