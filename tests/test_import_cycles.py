"""No import cycles between the modules of src/gaitexp, read statically from their source.

Every ``import`` and ``from ... import`` counts, at module level or inside a function (a
function-level import that closes a loop is a loop all the same: it only postpones it to
run time). An import names the module it loads: ``from .base import X`` -> ``base.py``,
``from . import prepared_cache`` -> ``prepared_cache.py``, ``from .. import __version__``
-> ``gaitexp/__init__.py``. The package ``__init__`` that Python runs on the way is not
counted as imported (a package importing its own modules is no loop). Imports by
``importlib.import_module`` are strings, not read here.
"""
from __future__ import annotations

import ast
from pathlib import Path

SRC = Path(__file__).resolve().parents[1] / "src"
PACKAGE = SRC / "gaitexp"


def module_name(path: Path, src: Path) -> str:
    parts = path.relative_to(src).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def import_graph(root: Path = PACKAGE) -> dict[str, dict[str, int]]:
    """module -> {imported module of the package: line of the first import}."""
    files = {module_name(p, root.parent): p for p in sorted(root.rglob("*.py"))}
    packages = {module_name(p, root.parent) for p in root.rglob("__init__.py")}

    def known(name: str | None) -> str | None:
        while name:
            if name in files:
                return name
            name = name.rpartition(".")[0]  # gaitexp.engine.job.run_job -> gaitexp.engine.job
        return None

    graph: dict[str, dict[str, int]] = {}
    for mod, path in files.items():
        here = mod if mod in packages else mod.rpartition(".")[0]
        edges = graph.setdefault(mod, {})
        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            targets = []
            if isinstance(node, ast.Import):
                targets = [known(a.name) for a in node.names]
            elif isinstance(node, ast.ImportFrom):
                if node.level:
                    base = here.split(".")
                    base = ".".join(base[: len(base) - node.level + 1])
                    source = f"{base}.{node.module}" if node.module else base
                else:
                    source = node.module or ""
                for a in node.names:  # a name may be a module of the package (from . import job)
                    targets.append(known(f"{source}.{a.name}") if f"{source}.{a.name}" in files else known(source))
            for t in targets:
                if t is not None and t != mod:
                    edges.setdefault(t, node.lineno)
    return graph


def cycles(graph: dict[str, dict[str, int]]) -> list[list[str]]:
    """The strongly connected components with more than one module (Tarjan), each sorted."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    out: list[list[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in graph.get(v, {}):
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
                out.append(sorted(comp))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return out


def describe(comp: list[str], graph: dict[str, dict[str, int]]) -> str:
    inside = set(comp)
    ties = [f"{a} -> {b} (line {line})" for a in comp for b, line in graph[a].items() if b in inside]
    return "; ".join(ties)


def test_the_package_has_no_import_cycle():
    graph = import_graph()
    assert len(graph) > 100 and sum(map(len, graph.values())) > 200  # the whole package was read
    found = cycles(graph)
    assert not found, "import cycles: " + " | ".join(describe(c, graph) for c in found)


def test_the_check_finds_a_cycle_through_a_function_level_import(tmp_path):
    pkg = tmp_path / "gaitexp"
    (pkg / "smoothers").mkdir(parents=True)
    (pkg / "__init__.py").write_text("")
    (pkg / "smoothers" / "__init__.py").write_text("from .kalman import KalmanSmoother\n")
    (pkg / "smoothers" / "kalman.py").write_text("def loop():\n    from .kalman_kernel import kalman_loop\n")
    (pkg / "smoothers" / "kalman_kernel.py").write_text("from .kalman import NO_RATE_VAR\n")
    (pkg / "run.py").write_text("from . import store\n")
    (pkg / "store.py").write_text("def load():\n    from gaitexp.run import Prepared\n")
    found = cycles(import_graph(pkg))
    assert found == [["gaitexp.run", "gaitexp.store"], ["gaitexp.smoothers.kalman", "gaitexp.smoothers.kalman_kernel"]]
