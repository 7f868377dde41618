"""The package's layers: a module of sphpetsc/ imports only from its own layer
or the layers below it, and no chain of imports between its modules comes
back to where it started.

The layers are read from the table under "## Layers" in docs/ARCHITECTURE.md
(layer number, folder or top-level modules, what it owns), so the document
cannot part from the code: a module in no layer, an entry that names no
module, an import upward and a cycle all fail here. Every import counts:
at module level, inside functions and under ``if TYPE_CHECKING:`` (marked
so in the messages: it does not run, but the module still depends on what
it names). ``from a.b import c`` is an import of the module a.b.c when
there is one, else of a.b; the packages an import loads on the way (a's
and a.b's ``__init__``) are not counted.
"""
from __future__ import annotations

import ast
import re
from dataclasses import dataclass
from pathlib import Path

import pytest

from sph_setup import REPO

pytestmark = pytest.mark.skip_in_parallel  # reads files only

DOC = REPO / "docs" / "ARCHITECTURE.md"
PACKAGE = REPO / "sphpetsc"


@dataclass(frozen=True)
class Import:
    source: str  # the importing module, dotted
    target: str  # the imported module of the package, dotted
    line: int
    type_checking: bool  # under ``if TYPE_CHECKING:``


def read_layers(text: str) -> dict[str, int]:
    """The entries of the table under ``## Layers`` (``core/``, ``errors.py``,
    relative to sphpetsc/) and their layer numbers; the numbers must run
    0, 1, 2, ... down the table, lowest first."""
    section = re.search(r"^## Layers\s*$(.*?)(?=^#)", text + "\n#", re.M | re.S)
    assert section, "docs/ARCHITECTURE.md has no '## Layers' section"
    layers: dict[str, int] = {}
    numbers = []
    for row in section.group(1).splitlines():
        cells = [c.strip() for c in row.strip().strip("|").split("|")] if row.lstrip().startswith("|") else []
        if len(cells) < 3 or not cells[0].isdigit():
            continue
        numbers.append(int(cells[0]))
        entries = re.findall(r"`([^`]+)`", cells[1])
        assert entries, f"layer {cells[0]} names no folder or module: {row!r}"
        for entry in entries:
            assert entry not in layers, f"{entry} is in layers {layers[entry]} and {cells[0]}"
            layers[entry] = int(cells[0])
    assert numbers == list(range(len(numbers))) and numbers, f"the layers are numbered {numbers}, not 0, 1, 2, ..."
    return layers


def package_modules(package: Path) -> dict[str, Path]:
    """Every module of the package by dotted name (a folder's by its own
    name, from its ``__init__.py``)."""
    out = {}
    for path in sorted(package.rglob("*.py")):
        parts = list(path.relative_to(package.parent).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts.pop()
        out[".".join(parts)] = path
    return out


def layer_of(module: str, path: Path, package: Path, layers: dict[str, int]) -> int | None:
    """The layer of a module: its file's entry (``errors.py``) or its
    folder's (``core/``, the nearest one); None in none."""
    rel = path.relative_to(package).as_posix()
    if rel in layers:
        return layers[rel]
    folders = [entry for entry in layers if entry.endswith("/") and rel.startswith(entry)]
    return layers[max(folders, key=len)] if folders else None


def _type_checking(node: ast.If) -> bool:
    test = node.test
    return (isinstance(test, ast.Name) and test.id == "TYPE_CHECKING") or (
        isinstance(test, ast.Attribute) and test.attr == "TYPE_CHECKING")


def imports_of(module: str, path: Path, modules: dict[str, Path]) -> tuple[list[Import], list[str]]:
    """The package's modules that ``module`` imports, anywhere in it, and
    its imports of the package's names that resolve to no module (each
    ``line: statement``)."""
    root = module.split(".")[0]
    tree = ast.parse(path.read_text(), filename=str(path))
    guarded = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.If) and _type_checking(node):
            guarded.update(id(inner) for stmt in node.body for inner in ast.walk(stmt))
    found, unknown = [], []

    def add(target: str | None, node: ast.stmt) -> None:
        if target is None:
            unknown.append(f"{node.lineno}: {ast.unparse(node)}")
        elif target != module:
            found.append(Import(module, target, node.lineno, id(node) in guarded))

    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for alias in node.names:
                if alias.name == root or alias.name.startswith(root + "."):
                    add(alias.name if alias.name in modules else None, node)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                package = module.split(".") if path.name == "__init__.py" else module.split(".")[:-1]
                base = ".".join(package[: len(package) - node.level + 1] + ([node.module] if node.module else []))
            else:
                base = node.module or ""
            if base != root and not base.startswith(root + "."):
                continue
            for alias in node.names:
                sub = f"{base}.{alias.name}"
                add(sub if sub in modules else base if base in modules else None, node)
    return found, unknown


def package_imports(package: Path) -> tuple[dict[str, Path], list[Import], list[str]]:
    """The package's modules, their imports of each other, and the imports
    that name no module of it (``file:line: statement``)."""
    modules = package_modules(package)
    edges, unknown = [], []
    for name, path in modules.items():
        found, bad = imports_of(name, path, modules)
        edges += found
        unknown += [f"{path.relative_to(package.parent)}:{b}" for b in bad]
    return modules, edges, unknown


def _where(edge: Import, modules: dict[str, Path], package: Path) -> str:
    tag = " (under TYPE_CHECKING)" if edge.type_checking else ""
    return f"{modules[edge.source].relative_to(package.parent)}:{edge.line}{tag}"


def upward_imports(package: Path, layers: dict[str, int]) -> list[str]:
    """Each import of a module from a higher layer than the importer's."""
    modules, edges, _ = package_imports(package)
    layer = {m: layer_of(m, p, package, layers) for m, p in modules.items()}
    return [f"{_where(e, modules, package)}: {e.source} (layer {layer[e.source]}) imports {e.target} "
            f"(layer {layer[e.target]})"
            for e in edges if None not in (layer[e.source], layer[e.target]) and layer[e.target] > layer[e.source]]


def import_cycles(package: Path) -> list[str]:
    """The import cycles between the package's modules: per strongly connected
    set of modules, one cycle through it (each import with its line), then
    every import among the set's modules."""
    modules, edges, _ = package_imports(package)
    graph: dict[str, dict[str, Import]] = {m: {} for m in modules}
    for e in edges:
        graph[e.source].setdefault(e.target, e)
    # Tarjan's strongly connected components (iterative).
    index, low, on_stack, stack, components, counter = {}, {}, set(), [], [], [0]
    for start in graph:
        if start in index:
            continue
        work = [(start, iter(graph[start]))]
        index[start] = low[start] = counter[0]
        counter[0] += 1
        stack.append(start)
        on_stack.add(start)
        while work:
            node, children = work[-1]
            for child in children:
                if child not in index:
                    index[child] = low[child] = counter[0]
                    counter[0] += 1
                    stack.append(child)
                    on_stack.add(child)
                    work.append((child, iter(graph[child])))
                    break
                if child in on_stack:
                    low[node] = min(low[node], index[child])
            else:
                work.pop()
                if work:
                    low[work[-1][0]] = min(low[work[-1][0]], low[node])
                if low[node] == index[node]:
                    component = []
                    while True:
                        member = stack.pop()
                        on_stack.discard(member)
                        component.append(member)
                        if member == node:
                            break
                    if len(component) > 1:
                        components.append(sorted(component))
    out = []
    for component in sorted(components):
        members = set(component)
        # The shortest way back to the first module, by breadth-first search within the component.
        first = component[0]
        previous: dict[str, str] = {}
        frontier = [first]
        while frontier and first not in previous:
            nxt = []
            for node in frontier:
                for child in graph[node]:
                    if child in members and child not in previous:
                        previous[child] = node
                        nxt.append(child)
            frontier = nxt
        path = [first]
        while len(path) == 1 or path[-1] != first:
            path.append(previous[path[-1]])
        path.reverse()
        steps = [graph[a][b] for a, b in zip(path, path[1:])]
        within = dict.fromkeys(f"{_where(e, modules, package)} -> {e.target}" for e in edges
                               if e.source in members and e.target in members)
        out.append(f"{' -> '.join(path)} ({'; '.join(_where(s, modules, package) for s in steps)}); "
                   f"every import among {', '.join(component)}: {'; '.join(within)}")
    return out


# -- the package ---------------------------------------------------------------------------------------------


def test_the_layers_table_names_every_module_once():
    layers = read_layers(DOC.read_text())
    for entry in layers:
        target = PACKAGE / entry
        assert (target.is_dir() and (target / "__init__.py").exists()) if entry.endswith("/") else (
            entry.endswith(".py") and target.is_file()), f"the layers table names {entry}, which sphpetsc/ has not"
    unplaced = [str(p.relative_to(REPO)) for m, p in package_modules(PACKAGE).items()
                if layer_of(m, p, PACKAGE, layers) is None]
    assert not unplaced, f"modules in no layer of docs/ARCHITECTURE.md: {unplaced}"


def test_every_import_of_the_package_names_a_module():
    _, _, unknown = package_imports(PACKAGE)
    assert not unknown, "imports of no module of the package:\n" + "\n".join(unknown)


def test_modules_import_only_from_their_layer_or_below():
    upward = upward_imports(PACKAGE, read_layers(DOC.read_text()))
    assert not upward, f"{len(upward)} imports go up the layers of docs/ARCHITECTURE.md:\n" + "\n".join(upward)


def test_no_import_cycle_between_modules():
    cycles = import_cycles(PACKAGE)
    assert not cycles, f"{len(cycles)} import cycles:\n" + "\n".join(cycles)


# -- the checks themselves, on a made-up package -------------------------------------------------------------

TABLE = """# x

## Layers

| layer | folder or top-level modules | owns |
|---|---|---|
| 0 | `base.py` | the bottom |
| 1 | `low/` | the middle |
| 2 | `high/`, `app.py` | the top |

## Next
"""


def _package(root: Path, files: dict[str, str]) -> Path:
    package = root / "pkg"
    for name, source in {"__init__.py": "", "low/__init__.py": "", "high/__init__.py": "", **files}.items():
        (package / name).parent.mkdir(parents=True, exist_ok=True)
        (package / name).write_text(source)
    return package


def test_the_table_is_read_in_order():
    assert read_layers(TABLE) == {"base.py": 0, "low/": 1, "high/": 2, "app.py": 2}
    with pytest.raises(AssertionError, match="numbered"):
        read_layers(TABLE.replace("| 1 |", "| 3 |"))
    with pytest.raises(AssertionError, match="no '## Layers'"):
        read_layers("# x\n")


def test_the_checks_catch_what_they_should(tmp_path):
    package = _package(tmp_path, {
        "base.py": "from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n    from pkg.low import a\n",
        "low/a.py": "import numpy\nfrom . import b\n",
        "low/b.py": "def f():\n    from pkg.low.a import thing\n    from pkg.high import c\n",
        "high/c.py": "from ..low import a\nfrom pkg.low import thing\n",
        "app.py": "import pkg.high.c\nfrom pkg.high import c, d\nfrom pkg import base\n",
        "high/d.py": "",
    })
    layers = read_layers(TABLE)
    modules = package_modules(package)
    assert sorted(modules) == ["pkg", "pkg.app", "pkg.base", "pkg.high", "pkg.high.c", "pkg.high.d", "pkg.low",
                               "pkg.low.a", "pkg.low.b"]
    assert layer_of("pkg.low.a", modules["pkg.low.a"], package, layers) == 1
    assert layer_of("pkg", modules["pkg"], package, layers) is None  # the package's own __init__.py: no entry
    edges = imports_of("pkg.low.b", modules["pkg.low.b"], modules)[0]
    assert [(e.target, e.line) for e in edges] == [("pkg.low.a", 2), ("pkg.high.c", 3)]  # inside a function too
    assert [e.target for e in imports_of("pkg.high.c", modules["pkg.high.c"], modules)[0]] == [
        "pkg.low.a", "pkg.low"]  # relative; a name of a folder's __init__ is an import of the folder
    assert [e.target for e in imports_of("pkg.app", modules["pkg.app"], modules)[0]] == [
        "pkg.high.c", "pkg.high.c", "pkg.high.d", "pkg.base"]
    upward = upward_imports(package, layers)
    assert upward == [
        "pkg/base.py:3 (under TYPE_CHECKING): pkg.base (layer 0) imports pkg.low.a (layer 1)",
        "pkg/low/b.py:3: pkg.low.b (layer 1) imports pkg.high.c (layer 2)"]
    cycles = import_cycles(package)
    assert len(cycles) == 1 and cycles[0].startswith("pkg.high.c -> pkg.low.a -> pkg.low.b -> pkg.high.c")
    assert "(pkg/high/c.py:1; pkg/low/a.py:2; pkg/low/b.py:3); every import among pkg.high.c, pkg.low.a, " in cycles[0]
    assert cycles[0].endswith("pkg/low/b.py:2 -> pkg.low.a; pkg/low/b.py:3 -> pkg.high.c")
    # An import of a name of the package that is no module of it.
    (package / "low" / "b.py").write_text("import pkg.nowhere\n")
    assert package_imports(package)[2] == ["pkg/low/b.py:1: import pkg.nowhere"]
