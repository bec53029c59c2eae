"""The house rule: imports flow one way, with no circle and no arrow climbing back up a layer.

The import graph is read from the source with ``ast`` (nothing is imported): every ``import``
and ``from ... import`` anywhere in a module counts, lazy ones inside functions included. A
name taken from a package's ``__init__`` counts as an import of the submodule that defines it
(the ``__init__`` files are the public faces, not nodes of the graph). Layers, bottom first:

    0  hybridcv (version), hybridcv.errors, hybridcv.io, hybridcv.outcomes, hybridcv.data,
       hybridcv.protocol,
       hybridcv.fock
    1  hybridcv.models, hybridcv.circuits
    2  hybridcv.records
    3  hybridcv.train
    4  hybridcv.noise
    5  hybridcv.sweep
    6  hybridcv.analysis
    7  hybridcv.export
    8  hybridcv.cli, hybridcv.__main__, hybridcv.examples

A module may import its own layer (without a circle) or any layer below; an import of a higher
layer is an *upward arrow*. Circles are looked for between modules and between packages (the
subpackages and top-level modules above).

Run ``python tests/test_architecture.py [SRC]`` for the full report (circles, upward arrows,
largest files and functions) of a source tree (default: this checkout's ``src``).
"""

from __future__ import annotations

import ast
import sys
from pathlib import Path

SRC = Path(__file__).resolve().parents[1] / "src"
PACKAGE = "hybridcv"
LAYERS: tuple[tuple[str, ...], ...] = (
    ("hybridcv", "hybridcv.errors", "hybridcv.io", "hybridcv.outcomes", "hybridcv.data",
     "hybridcv.protocol", "hybridcv.paper_networks",
     "hybridcv.fock"),
    ("hybridcv.models", "hybridcv.circuits"),
    ("hybridcv.records",),
    ("hybridcv.train",),
    ("hybridcv.noise",),
    ("hybridcv.sweep",),
    ("hybridcv.analysis",),
    ("hybridcv.export",),
    ("hybridcv.cli", "hybridcv.__main__", "hybridcv.examples"),
)


def _modname(path: Path, root: Path) -> str:
    m = ".".join(path.relative_to(root).with_suffix("").parts)
    return m[: -len(".__init__")] if m.endswith(".__init__") else m


def parse(src: Path = SRC) -> tuple[dict[str, ast.Module], set[str]]:
    """``({module: ast}, faces)`` of the package under ``src``; faces are the ``__init__``s."""
    pkg = src / PACKAGE
    trees, faces = {}, set()
    for p in sorted(pkg.rglob("*.py")):
        name = _modname(p, src)
        trees[name] = ast.parse(p.read_text(encoding="utf-8"), filename=str(p))
        if p.name == "__init__.py":
            faces.add(name)
    return trees, faces


def _targets(node: ast.AST, here: str, faces: set[str]) -> list[tuple[str, str | None]]:
    if isinstance(node, ast.Import):
        return [(a.name, None) for a in node.names]
    if isinstance(node, ast.ImportFrom):
        base = node.module or ""
        if node.level:
            parts = here.split(".")
            keep = len(parts) - node.level + (1 if here in faces else 0)
            base = ".".join(parts[:keep] + ([node.module] if node.module else []))
        return [(base, a.name) for a in node.names]
    return []


def import_graph(src: Path = SRC) -> dict[str, set[str]]:
    """``{module: {imported module}}`` over the package's non-``__init__`` modules."""
    trees, faces = parse(src)
    provides: dict[tuple[str, str], str] = {}
    for face in faces:
        for node in ast.walk(trees[face]):
            for base, name in _targets(node, face, faces):
                if name and base in trees:
                    provides[(face, name)] = base

    def resolve(base: str, name: str | None) -> str | None:
        if name and f"{base}.{name}" in trees:
            return f"{base}.{name}"
        seen: set[str] = set()
        while base in faces and name and (base, name) in provides and base not in seen:
            seen.add(base)
            base = provides[(base, name)]
        return None if base in faces else base

    edges: dict[str, set[str]] = {m: set() for m in trees if m not in faces}
    for m in edges:
        for node in ast.walk(trees[m]):
            for base, name in _targets(node, m, faces):
                if base.split(".")[0] != PACKAGE:
                    continue
                t = resolve(base, name)
                if t and t != m and t in edges:
                    edges[m].add(t)
    return edges


def cycles(edges: dict[str, set[str]]) -> list[list[str]]:
    """The circles a depth-first search meets (each as ``[a, b, ..., a]``)."""
    state: dict[str, int] = {}
    stack: list[str] = []
    found: list[list[str]] = []

    def dfs(u: str) -> None:
        state[u] = 1
        stack.append(u)
        for v in sorted(edges.get(u, ())):
            if state.get(v) == 1:
                found.append(stack[stack.index(v):] + [v])
            elif v not in state:
                dfs(v)
        stack.pop()
        state[u] = 2

    for m in sorted(edges):
        if m not in state:
            dfs(m)
    return found


def layer_of(module: str) -> tuple[int, str]:
    """``(rank, group)`` of a module: the longest matching entry of :data:`LAYERS`."""
    best = (-1, "", -1)
    for rank, groups in enumerate(LAYERS):
        for g in groups:
            if (module == g or module.startswith(g + ".")) and len(g) > best[2]:
                best = (rank, g, len(g))
    if best[0] < 0:
        raise ValueError(f"module {module} belongs to no layer; add it to LAYERS")
    return best[0], best[1]


def package_graph(edges: dict[str, set[str]]) -> dict[str, set[str]]:
    """The graph between the groups of :data:`LAYERS` (subpackages and top-level modules)."""
    out: dict[str, set[str]] = {}
    for u, vs in edges.items():
        gu = layer_of(u)[1]
        out.setdefault(gu, set())
        for v in vs:
            gv = layer_of(v)[1]
            if gv != gu:
                out[gu].add(gv)
    return out


def upward_arrows(edges: dict[str, set[str]]) -> list[tuple[str, str]]:
    """Imports of a higher layer, ``(importer, imported)``."""
    return sorted((u, v) for u, vs in edges.items() for v in vs
                  if layer_of(v)[0] > layer_of(u)[0])


def function_sizes(src: Path = SRC) -> list[tuple[int, str]]:
    """``(lines, module:function)`` of every function and method, largest first."""
    trees, _ = parse(src)
    out = []
    for m, tree in trees.items():
        for node in ast.walk(tree):
            if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef):
                out.append((node.end_lineno - node.lineno + 1, f"{m}:{node.name}"))
    return sorted(out, reverse=True)


def file_sizes(src: Path = SRC) -> list[tuple[int, str]]:
    return sorted(((len(p.read_text().splitlines()), str(p.relative_to(src)))
                   for p in (src / PACKAGE).rglob("*.py")), reverse=True)


# ---- the tests ---------------------------------------------------------------------------------
def test_no_module_circles():
    assert cycles(import_graph()) == []


def test_no_package_circles():
    assert cycles(package_graph(import_graph())) == []


def test_no_upward_imports():
    assert upward_arrows(import_graph()) == []


def test_every_module_has_a_layer():
    for m in import_graph():
        layer_of(m)


def test_checker_sees_a_lazy_upward_import(tmp_path):
    """The checker itself: a lazy import inside a function, climbing up, and a circle."""
    pkg = tmp_path / PACKAGE
    (pkg / "fock").mkdir(parents=True)
    (pkg / "cli").mkdir()
    (pkg / "__init__.py").write_text("")
    (pkg / "fock" / "__init__.py").write_text("from hybridcv.fock.a import f\n")
    (pkg / "fock" / "a.py").write_text("def f():\n    from hybridcv.cli import b\n")
    (pkg / "cli" / "__init__.py").write_text("")
    (pkg / "cli" / "b.py").write_text("from hybridcv.fock import f\n")
    edges = import_graph(tmp_path)
    assert edges == {"hybridcv.fock.a": {"hybridcv.cli.b"}, "hybridcv.cli.b": {"hybridcv.fock.a"}}
    assert upward_arrows(edges) == [("hybridcv.fock.a", "hybridcv.cli.b")]
    assert cycles(edges) == [["hybridcv.cli.b", "hybridcv.fock.a", "hybridcv.cli.b"]]


def main(argv: list[str]) -> int:
    src = Path(argv[0]) if argv else SRC
    edges = import_graph(src)
    mod_cycles, pkg_cycles = cycles(edges), cycles(package_graph(edges))
    up = upward_arrows(edges)
    print(f"modules: {len(edges)}, import edges: {sum(map(len, edges.values()))}")
    print(f"module circles: {len(mod_cycles)}")
    for c in mod_cycles:
        print("  " + " -> ".join(x.removeprefix(PACKAGE + ".") for x in c))
    print(f"package circles: {len(pkg_cycles)}")
    for c in pkg_cycles:
        print("  " + " -> ".join(c))
    print(f"upward arrows: {len(up)}")
    for u, v in up:
        print(f"  {u.removeprefix(PACKAGE + '.')} -> {v.removeprefix(PACKAGE + '.')}")
    print("largest files (lines):")
    for n, f in file_sizes(src)[:12]:
        print(f"  {n:5d}  {f}")
    print("largest functions (lines):")
    for n, f in function_sizes(src)[:12]:
        print(f"  {n:5d}  {f.removeprefix(PACKAGE + '.')}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))


def test_the_heavy_first_schedule_names_existing_test_files():
    from conftest import HEAVY_FIRST

    root = Path(__file__).resolve().parent.parent
    assert len(set(HEAVY_FIRST)) == len(HEAVY_FIRST)
    assert [f for f in HEAVY_FIRST if not (root / f).is_file()] == []


def test_no_public_name_shadows_a_submodule():
    """``hybridcv.fock.simulate`` was both a function and a module: ``hybridcv.fock.simulate.X``
    then named the function's attribute. No package's attribute may share a submodule's name
    unless it is that submodule."""
    import importlib
    import pkgutil
    import types

    import hybridcv

    shadows = []
    for info in [None, *pkgutil.walk_packages(hybridcv.__path__, "hybridcv.")]:
        if info is not None and not info.ispkg:
            continue
        pkg = hybridcv if info is None else importlib.import_module(info.name)
        for sub in pkgutil.iter_modules(pkg.__path__):
            attr = getattr(pkg, sub.name, None)
            if attr is not None and not isinstance(attr, types.ModuleType):
                shadows.append(f"{pkg.__name__}.{sub.name}")
    assert shadows == []
