"""No two modules import each other (at top level or inside a function): such a pair is
one idea split in two, or a shared piece that belongs in a module of its own."""

from __future__ import annotations

import ast
from pathlib import Path

SRC = Path(__file__).resolve().parents[1] / "src"


def _imports(path: Path) -> set[str]:
    tree = ast.parse(path.read_text())
    guarded: set[int] = set()  # nodes under `if TYPE_CHECKING:` are not imports at run time
    for node in ast.walk(tree):
        if isinstance(node, ast.If) and "TYPE_CHECKING" in ast.unparse(node.test):
            guarded |= {id(n) for n in ast.walk(node)}
    out: set[str] = set()
    for node in ast.walk(tree):
        if id(node) in guarded:
            continue
        if isinstance(node, ast.ImportFrom) and node.module and node.module.startswith("triswerve"):
            out.add(node.module)
            out |= {f"{node.module}.{a.name}" for a in node.names}  # `from pkg import mod`
        elif isinstance(node, ast.Import):
            out |= {a.name for a in node.names if a.name.startswith("triswerve")}
    return out


def test_no_two_modules_import_each_other() -> None:
    graph = {}
    for f in SRC.rglob("*.py"):
        parts = f.relative_to(SRC).with_suffix("").parts
        if parts[-1] == "__init__":
            continue  # packages re-export; their submodules are what import
        graph[".".join(parts)] = _imports(f)
    pairs = sorted({tuple(sorted((a, b))) for a, deps in graph.items() for b in deps
                    if b in graph and a in graph[b] and a != b})
    assert pairs == [], pairs
