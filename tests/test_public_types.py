"""No ``Any`` in a public signature: every public function, class (its constructor and
dataclass fields) and public method of every triswerve module has precise types.

Private names (a leading underscore) may keep ``Any`` where it is honest.  numpy's own
aliases are not counted: ``ArrayLike`` (a union with ``dtype[Any]`` inside) and the
shape parameter of ``NDArray[...]`` (``ndarray[tuple[Any, ...], dtype[...]]``).
"""

from __future__ import annotations

import ast
import dataclasses
import importlib
import inspect
import pkgutil
import types
import typing
from collections.abc import Callable, Iterator

import numpy as np
import numpy.typing as npt
import pytest

import triswerve
from triswerve.types import JsonObject

SKIPPED = ("triswerve.__main__",)  # runs the CLI when imported

_ARRAY_LIKE = frozenset(typing.get_args(npt.ArrayLike))


def any_in(hint: object) -> bool:
    """Whether ``typing.Any`` occurs in a resolved type hint (numpy's aliases aside)."""
    if hint is typing.Any:
        return True
    args = typing.get_args(hint)
    origin = typing.get_origin(hint)
    if origin in (typing.Union, types.UnionType) and _ARRAY_LIKE <= set(args):
        args = tuple(a for a in args if a not in _ARRAY_LIKE)
    if origin is np.ndarray:
        args = args[1:]  # the shape; NDArray leaves it open
    return any(any_in(x) for a in args for x in (a if isinstance(a, list) else [a]))


def _type_checking_names(module: types.ModuleType) -> dict[str, object]:
    """What the module imports under ``if TYPE_CHECKING:`` (its annotations use it)."""
    ns: dict[str, object] = {}
    try:
        source = inspect.getsource(module)
    except OSError:  # an empty package __init__
        return ns
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.If) and "TYPE_CHECKING" in ast.unparse(node.test):
            code = compile(ast.Module(body=node.body, type_ignores=[]), module.__name__, "exec")
            exec(code, dict(vars(module)), ns)
    return ns


def _public(module: types.ModuleType) -> Iterator[tuple[str, Callable[..., object] | type]]:
    for name, obj in vars(module).items():
        if name.startswith("_") or getattr(obj, "__module__", None) != module.__name__:
            continue
        if inspect.isfunction(obj):
            yield name, obj
        elif inspect.isclass(obj):
            if "__init__" in vars(obj):
                yield f"{name}.__init__", obj.__init__
            if dataclasses.is_dataclass(obj):
                yield f"{name} (fields)", obj
            for attr, member in vars(obj).items():
                if attr.startswith("_"):
                    continue
                if isinstance(member, (staticmethod, classmethod)):
                    member = member.__func__
                if isinstance(member, property):
                    member = member.fget
                if inspect.isfunction(member):
                    yield f"{name}.{attr}", member


def _modules() -> list[str]:
    return sorted(m.name for m in pkgutil.walk_packages(triswerve.__path__, "triswerve.")
                  if not m.name.startswith(SKIPPED))


def test_the_check_can_fail() -> None:
    assert any_in(dict[str, typing.Any])
    assert any_in(list[typing.Any] | None)
    assert any_in(typing.Callable[[typing.Any], int])
    assert any_in(tuple[npt.NDArray[np.float64], dict[str, typing.Any]])
    assert not any_in(npt.NDArray[np.float64])
    assert not any_in(npt.ArrayLike | None)
    assert not any_in(typing.Callable[..., int])
    assert not any_in(dict[str, object])
    assert not any_in(JsonObject)


@pytest.mark.parametrize("name", _modules())
def test_no_any_in_public_signatures(name: str) -> None:
    module = importlib.import_module(name)
    local = _type_checking_names(module)
    found = []
    for where, obj in _public(module):
        hints = typing.get_type_hints(obj, globalns=vars(module), localns=local)
        found += [f"{where}: {param}: {hint}" for param, hint in hints.items()
                  if not param.startswith("_") and any_in(hint)]
    assert not found, "\n".join(found)


def test_every_module_is_walked() -> None:
    names = _modules()
    for expected in ("triswerve.tracking", "triswerve.analysis.history",
                     "triswerve.sim.runner", "triswerve.stress.campaign", "triswerve.cli.track",
                     "triswerve.experiments.executor", "triswerve.experiments.fits"):
        assert expected in names
