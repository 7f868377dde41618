"""The analysis layer's imports go one way: nothing above it (setup, run,
cli), no cycle among its modules, none hidden in a function; and the layers
below it do not import it (the budget sums are the core's)."""
from __future__ import annotations

import ast
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[1] / "sphpetsc"
ANALYSIS = sorted((PACKAGE / "analysis").glob("*.py"))
#: the layers above the analysis (sphpetsc.<name> and below)
ABOVE = ("setup", "run", "cli", "__main__")
#: the layers below it, which must not import it
BELOW = ("core", "materials", "io", "parallel", "solvers", "schemes")


def module_name(path: Path) -> str:
    parts = path.relative_to(PACKAGE.parent).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def imports(path: Path) -> list[tuple[str, bool]]:
    """(imported sphpetsc module, at module level?) of every import in
    ``path``; ``from pkg import name`` counts as pkg.name when that is a module."""
    tree = ast.parse(path.read_text(), str(path))
    top = {id(node) for node in tree.body}
    top |= {id(n) for node in tree.body if isinstance(node, ast.If) for n in ast.walk(node)}  # TYPE_CHECKING
    out = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            names = [node.module]
            for a in node.names:
                sub = PACKAGE.parent.joinpath(*node.module.split("."), a.name)
                if sub.with_suffix(".py").exists() or (sub / "__init__.py").exists():
                    names.append(f"{node.module}.{a.name}")
        else:
            continue
        out += [(n, id(node) in top) for n in names if n == "sphpetsc" or n.startswith("sphpetsc.")]
    return out


@pytest.mark.parametrize("path", ANALYSIS, ids=lambda p: p.name)
def test_analysis_imports_nothing_above_it(path):
    bad = [n for n, _ in imports(path) if n.split(".")[1:2] and n.split(".")[1] in ABOVE]
    assert not bad, f"{path.name} imports {bad} (above the analysis layer)"


def test_analysis_modules_import_each_other_one_way_at_module_level():
    graph = {}
    for path in ANALYSIS:
        mine = module_name(path)
        found = imports(path)
        hidden = [n for n, top in found if not top and n.startswith("sphpetsc.analysis")]
        assert not hidden, f"{mine} imports {hidden} inside a function"
        graph[mine] = {n for n, _ in found if n.startswith("sphpetsc.analysis.") and n != mine}
    # the registry (and measure_run, by it) sits below the kinds
    assert not graph["sphpetsc.analysis.measures"] & {"sphpetsc.analysis.lengths", "sphpetsc.analysis.shock",
                                                      "sphpetsc.analysis.motion"}
    # no cycle (a depth-first search over the module-level imports)
    state: dict[str, int] = {}

    def visit(node: str, path: tuple[str, ...]) -> None:
        if state.get(node) == 1:
            pytest.fail(f"import cycle: {' -> '.join(path + (node,))}")
        if state.get(node) == 2 or node not in graph:
            return
        state[node] = 1
        for nxt in sorted(graph[node]):
            visit(nxt, path + (node,))
        state[node] = 2

    for node in graph:
        visit(node, ())


@pytest.mark.parametrize("layer", BELOW)
def test_the_layers_below_do_not_import_the_analysis(layer):
    for path in sorted((PACKAGE / layer).glob("*.py")):
        bad = [n for n, _ in imports(path) if n.startswith("sphpetsc.analysis")]
        assert not bad, f"{layer}/{path.name} imports {bad}"
