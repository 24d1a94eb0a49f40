"""The package's structure: layers as subpackages, one-way imports, small modules and functions.

import-linter (``make lint``) enforces the layer order; these tests measure what it does not:
import cycles between modules, function-local imports of omni_mj modules used to dodge a cycle,
``_private`` names imported across modules, and the size of modules and functions.
Run as a script (``python tests/test_layout.py``) to print the counts.
"""

from __future__ import annotations

import ast
from pathlib import Path

PACKAGE = Path(__file__).resolve().parents[1] / "src" / "omni_mj"

LAZY_ALLOWED: dict[tuple[str, str], str] = {
    ("omni_mj.cli.commands", "omni_mj.viz.recording"): "rerun (~0.3 s) loads only for replay",
    ("omni_mj.viz.artifacts", "omni_mj.viz.recording"): "rerun loads only when a run records",
}
"""Function-local omni_mj imports that are allowed, (importer, imported) → why."""

MAX_MODULE_LINES = 400
MAX_FUNCTION_LINES = 80


def _modules() -> dict[str, ast.Module]:
    out = {}
    for path in sorted(PACKAGE.rglob("*.py")):
        parts = path.relative_to(PACKAGE.parent).with_suffix("").parts
        name = ".".join(parts[:-1] if parts[-1] == "__init__" else parts)
        out[name] = ast.parse(path.read_text(encoding="utf-8"), str(path))
    return out


def _resolve(module: str, node: ast.ImportFrom, is_package: bool) -> str:
    if not node.level:
        return node.module or ""
    base = module.split(".") if is_package else module.split(".")[:-1]
    base = base[: len(base) - (node.level - 1)]
    return ".".join([*base, node.module] if node.module else base)


def _module_level(body: list[ast.stmt]) -> set[int]:
    """Statements run at import time: the module body and its if/try blocks (TYPE_CHECKING)."""
    ids = set()
    for node in body:
        ids.add(id(node))
        if isinstance(node, ast.If | ast.Try):
            for block in (node.body, node.orelse, getattr(node, "finalbody", [])):
                ids |= _module_level(block)
            for handler in getattr(node, "handlers", []):
                ids |= _module_level(handler.body)
    return ids


def _imports(mods: dict[str, ast.Module]) -> list[tuple[str, str, str, bool]]:
    """Every omni_mj import: (importer, imported module, imported name or "", at top level)."""
    found = []
    for name, tree in mods.items():
        is_package = (PACKAGE.parent / name.replace(".", "/") / "__init__.py").is_file()
        top = _module_level(tree.body)
        for node in ast.walk(tree):
            if isinstance(node, ast.Import):
                for alias in node.names:
                    if alias.name.startswith("omni_mj"):
                        found.append((name, alias.name, "", id(node) in top))
            elif isinstance(node, ast.ImportFrom):
                target = _resolve(name, node, is_package)
                if not target.startswith("omni_mj"):
                    continue
                for alias in node.names:
                    sub = f"{target}.{alias.name}"
                    if sub in mods:  # `from omni_mj.sim import plant` imports a module
                        found.append((name, sub, "", id(node) in top))
                    else:
                        found.append((name, target, alias.name, id(node) in top))
    return found


def module_cycles(mods: dict[str, ast.Module]) -> list[list[str]]:
    """Strongly connected components (size > 1) of the module import graph, top-level imports
    and function-local ones alike (a lazy import still makes a cycle)."""
    graph: dict[str, set[str]] = {m: set() for m in mods}
    for importer, imported, _, _ in _imports(mods):
        if imported in mods and imported != importer and not importer.startswith(imported + "."):
            graph[importer].add(imported)
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    sccs: list[list[str]] = []

    def visit(v: str) -> None:  # Tarjan's algorithm
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in graph[v]:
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
                sccs.append(sorted(comp))

    for v in graph:
        if v not in index:
            visit(v)
    return sccs


def local_imports(mods: dict[str, ast.Module]) -> list[tuple[str, str]]:
    """Function-local imports of omni_mj modules: (importer, imported)."""
    return sorted({(a, b) for a, b, _, top in _imports(mods) if not top})


def private_imports(mods: dict[str, ast.Module]) -> list[tuple[str, str]]:
    """``_private`` names imported from another module: (importer, module.name)."""
    return sorted(
        (a, f"{b}.{n}")
        for a, b, n, _ in _imports(mods)
        if n.startswith("_") and not n.startswith("__") and b != a
    )


def function_lengths(mods: dict[str, ast.Module]) -> list[tuple[int, str]]:
    """(lines, qualified name) of every function and method, longest first."""
    out = []
    for name, tree in mods.items():
        for node in ast.walk(tree):
            if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef):
                out.append((node.end_lineno - node.lineno + 1, f"{name}.{node.name}"))
    return sorted(out, reverse=True)


def module_lengths() -> list[tuple[int, str]]:
    """(lines, path) of every module, longest first."""
    return sorted(
        (len(p.read_text(encoding="utf-8").splitlines()), str(p.relative_to(PACKAGE)))
        for p in PACKAGE.rglob("*.py")
    )[::-1]


def subpackages() -> list[str]:
    return sorted(p.parent.name for p in PACKAGE.glob("*/__init__.py"))


def root_modules() -> list[str]:
    return sorted(p.name for p in PACKAGE.glob("*.py"))


def test_there_are_no_import_cycles() -> None:
    assert module_cycles(_modules()) == []


def test_no_function_local_imports_of_omni_mj_beyond_the_named_ones() -> None:
    assert set(local_imports(_modules())) <= set(LAZY_ALLOWED)
    assert len(LAZY_ALLOWED) <= 2


def test_no_private_names_imported_across_modules() -> None:
    assert private_imports(_modules()) == []


def test_layers_are_subpackages_and_the_root_is_small() -> None:
    assert len(subpackages()) >= 5
    assert len(root_modules()) <= 6, root_modules()


def test_modules_and_functions_are_small() -> None:
    longest_module = module_lengths()[0]
    longest_function = function_lengths(_modules())[0]
    assert longest_module[0] <= MAX_MODULE_LINES, longest_module
    assert longest_function[0] <= MAX_FUNCTION_LINES, longest_function


def test_the_audit_sees_a_cycle_and_a_lazy_import() -> None:
    """The measures themselves: a made-up package with a cycle through a lazy import."""
    a = ast.parse("import omni_mj.b\n")
    b = ast.parse("def f():\n    from omni_mj.a import _x\n")
    mods = {"omni_mj.a": a, "omni_mj.b": b}
    assert module_cycles(mods) == [["omni_mj.a", "omni_mj.b"]]
    assert local_imports(mods) == [("omni_mj.b", "omni_mj.a")]
    assert private_imports(mods) == [("omni_mj.b", "omni_mj.a._x")]


if __name__ == "__main__":
    mods = _modules()
    print(f"subpackages ({len(subpackages())}): {', '.join(subpackages())}")
    print(f"root modules ({len(root_modules())}): {', '.join(root_modules())}")
    print(f"import cycles: {len(module_cycles(mods))} {module_cycles(mods)}")
    print(f"function-local omni_mj imports: {len(local_imports(mods))}")
    for a, b in local_imports(mods):
        print(f"    {a} -> {b}")
    print(f"private cross-module imports: {len(private_imports(mods))}")
    for a, b in private_imports(mods):
        print(f"    {a} -> {b}")
    print("longest modules:", module_lengths()[:3])
    print("longest functions:", function_lengths(mods)[:5])
