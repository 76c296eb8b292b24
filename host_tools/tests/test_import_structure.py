"""The import structure: no circle between trunk_tools' modules (function-level imports included), nor
between its sub-packages (each is a layer: protocol, bus, sim, sweep, report, hil), and the protocol's
Python side (can_protocol) imports nothing of the host tools."""
from __future__ import annotations

import ast
from pathlib import Path

from trunk_tools.build_tree import HOST_TOOLS_DIR, PROTOCOL_PYTHON_DIR, REPO_ROOT


def modules(root: Path, package: str) -> dict[str, Path]:
    """Dotted module name -> file, for every .py under root/package (a package's name is its __init__)."""
    out = {}
    for f in sorted((root / package).rglob("*.py")):
        parts = list(f.relative_to(root).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts.pop()
        out[".".join(parts)] = f
    return out


def imported(name: str, path: Path) -> list[str]:
    """Every module the file imports, wherever the import stands (absolute names; relative ones resolved)."""
    is_package = path.name == "__init__.py"
    here = name.split(".") if is_package else name.split(".")[:-1]
    out = []
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            out += [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = here[:len(here) - node.level + 1] if node.level else []
            mod = ".".join(base + ([node.module] if node.module else []))
            out.append(mod)
            out += [f"{mod}.{a.name}" for a in node.names]  # `from pkg import module`; names that are not modules drop out
    return out


def graph(mods: dict[str, Path]) -> dict[str, set[str]]:
    return {m: {t for t in imported(m, f) if t in mods and t != m} for m, f in mods.items()}


def circles(g: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components with more than one module (Tarjan)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    found = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in sorted(g[v]):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                found.append(sorted(comp))

    for v in sorted(g):
        if v not in index:
            visit(v)
    return found


def test_the_walk_sees_function_level_and_relative_imports(tmp_path):
    pkg = tmp_path / "p"
    (pkg / "sub").mkdir(parents=True)
    (pkg / "__init__.py").write_text("")
    (pkg / "sub" / "__init__.py").write_text("")
    (pkg / "a.py").write_text("from .sub import b\n")
    (pkg / "sub" / "b.py").write_text("def f():\n    from ..a import x\n")
    (pkg / "c.py").write_text("from . import a\n")
    assert circles(graph(modules(tmp_path, "p"))) == [["p.a", "p.sub.b"]]


def test_trunk_tools_has_no_import_circle():
    g = graph(modules(HOST_TOOLS_DIR, "trunk_tools"))
    assert len(g) > 40  # the walk found the package
    assert circles(g) == []


def test_trunk_tools_sub_packages_import_each_other_one_way():
    def part(m: str) -> str:
        return ".".join(m.split(".")[:2])  # trunk_tools.hil.scenarios.command -> trunk_tools.hil

    parts: dict[str, set[str]] = {}
    for m, targets in graph(modules(HOST_TOOLS_DIR, "trunk_tools")).items():
        parts.setdefault(part(m), set()).update(part(t) for t in targets if part(t) != part(m))
    for t in {t for ts in parts.values() for t in ts}:
        parts.setdefault(t, set())
    assert circles(parts) == []


def test_the_protocol_imports_nothing_of_the_host_tools():
    files = list(modules(PROTOCOL_PYTHON_DIR, "trunk_can_protocol").items())
    files += [(f.stem, f) for f in sorted((REPO_ROOT / "can_protocol").glob("*.py"))]
    assert len(files) >= 5
    for name, f in files:
        bad = [m for m in imported(name, f) if m.split(".")[0] == "trunk_tools"]
        assert not bad, f"{f} imports {bad}"
