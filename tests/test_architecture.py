"""The layers import only those beneath them (footsteps -> plan -> torques), and codegen knows nothing
of walking."""

import ast
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[1] / "tvdcm_ocp"
# within a layer data flows one way too: references -> planning, robot -> control -> sim
LAYER = {"errors": 0, "_atomic": 0, "dynamics": 1, "references": 2.0, "planning": 2.5, "codegen": 3,
         "compiled": 3.5, "robot": 4.0, "control": 4.3, "sim": 4.6, "experiments": 5}
# codegen compiles any CasADi Function: it may use the base modules only
ALLOWED = {"codegen": {"errors", "_atomic", "codegen"}}


def _top(module: str) -> str | None:
    parts = module.split(".")
    return parts[1] if parts[0] == "tvdcm_ocp" and len(parts) > 1 else None


def _imports(path: Path):
    tree = ast.parse(path.read_text())
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            yield node.module, node.lineno
        elif isinstance(node, ast.Import):
            for alias in node.names:
                yield alias.name, node.lineno


MODULES = sorted(p for p in PACKAGE.rglob("*.py") if p.relative_to(PACKAGE).parts[0] != "__init__.py")


def test_every_package_module_belongs_to_a_layer():
    tops = {p.relative_to(PACKAGE).parts[0].removesuffix(".py") for p in MODULES}
    assert tops <= set(LAYER), tops - set(LAYER)


@pytest.mark.parametrize("path", MODULES, ids=lambda p: str(p.relative_to(PACKAGE)))
def test_module_imports_only_lower_layers(path):
    own = path.relative_to(PACKAGE).parts[0].removesuffix(".py")
    for module, line in _imports(path):
        top = _top(module)
        if top is None or top == own:
            continue
        if own in ALLOWED:
            assert top in ALLOWED[own], f"{path.name}:{line} imports {module}"
        else:
            assert LAYER[top] < LAYER[own], f"{path.name}:{line} (layer {LAYER[own]}) imports {module} (layer {LAYER[top]})"


def _module_name(path: Path) -> str:
    parts = list(path.relative_to(PACKAGE.parent).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


MODULE_PATHS = {_module_name(p): p for p in PACKAGE.rglob("*.py")}


def _imported_modules(name: str, source: str) -> set[str]:
    """The package modules that module ``name`` imports anywhere in its text: at the top, inside
    functions and classes, relative or absolute. ``from a.b import c`` is module a.b.c where c is
    one, else a.b."""
    path = MODULE_PATHS.get(name)
    package = name if path is not None and path.name == "__init__.py" else name.rpartition(".")[0]
    found = set()
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                anchor = package.split(".")[: len(package.split(".")) - node.level + 1]
                base = ".".join(anchor + ([base] if base else []))
            for alias in node.names:
                sub = f"{base}.{alias.name}"
                found.add(sub if sub in MODULE_PATHS else base)
        elif isinstance(node, ast.Import):
            found.update(alias.name for alias in node.names)
    return {m for m in found if m in MODULE_PATHS and m != name}


def _cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components with more than one module (Tarjan's algorithm, iterative)."""
    index, low, on_stack, stack, out = {}, {}, set(), [], []
    for root in sorted(graph):
        if root in index:
            continue
        work = [(root, iter(sorted(graph[root])))]
        index[root] = low[root] = len(index)
        stack.append(root)
        on_stack.add(root)
        while work:
            v, children = work[-1]
            w = next(children, None)
            if w is not None:
                if w not in index:
                    index[w] = low[w] = len(index)
                    stack.append(w)
                    on_stack.add(w)
                    work.append((w, iter(sorted(graph[w]))))
                elif w in on_stack:
                    low[v] = min(low[v], index[w])
                continue
            work.pop()
            if work:
                low[work[-1][0]] = min(low[work[-1][0]], low[v])
            if low[v] == index[v]:
                component = []
                while True:
                    w = stack.pop()
                    on_stack.discard(w)
                    component.append(w)
                    if w == v:
                        break
                if len(component) > 1:
                    out.append(sorted(component))
    return out


def test_the_package_has_no_import_cycle_even_through_imports_inside_functions():
    graph = {name: _imported_modules(name, path.read_text()) for name, path in MODULE_PATHS.items()}
    assert _cycles(graph) == []


def test_the_cycle_check_sees_a_cycle_closed_by_an_import_inside_a_function():
    # the shape of the cycle this package once had: a -> b at the top, b -> c, c -> a in a function
    a = "from tvdcm_ocp.control.walking.gait import GaitPhase\n"
    b = "import math\nfrom tvdcm_ocp.control.walking.swing import SwingParams\n"
    c = "def f():\n    from tvdcm_ocp.control.walking.controller import preview\n    return preview\n"
    graph = {"tvdcm_ocp.control.walking.controller": _imported_modules("tvdcm_ocp.control.walking.controller", a)}
    graph["tvdcm_ocp.control.walking.gait"] = _imported_modules("tvdcm_ocp.control.walking.gait", b)
    graph["tvdcm_ocp.control.walking.swing"] = _imported_modules("tvdcm_ocp.control.walking.swing", c)
    assert _cycles(graph) == [sorted(graph)]
    graph["tvdcm_ocp.control.walking.swing"] = _imported_modules("tvdcm_ocp.control.walking.swing", "import math\n")
    assert _cycles(graph) == []


def test_the_cycle_check_resolves_relative_imports_and_submodules_named_in_from_imports():
    assert _imported_modules("tvdcm_ocp.control.walking.controller", "from . import gait\nfrom ..reference import X\n") \
        == {"tvdcm_ocp.control.walking.gait", "tvdcm_ocp.control.reference"}
    assert _imported_modules("tvdcm_ocp.control.walking", "from .swing import SwingParams\n") \
        == {"tvdcm_ocp.control.walking.swing"}


# known debt, named so that it shrinks and nothing joins it (empty: keep it so)
SIZE_EXCEPTIONS: set = set()


def test_no_class_in_control_is_over_200_lines_nor_any_function_over_60():
    too_long = []
    for path in sorted((PACKAGE / "control").rglob("*.py")):
        where = str(path.relative_to(PACKAGE))
        for node in ast.walk(ast.parse(path.read_text())):
            limit = 200 if isinstance(node, ast.ClassDef) else 60 if isinstance(
                node, (ast.FunctionDef, ast.AsyncFunctionDef)) else None
            if limit and node.end_lineno - node.lineno + 1 > limit and (where, node.name) not in SIZE_EXCEPTIONS:
                too_long.append(f"{where}:{node.lineno} {node.name} ({node.end_lineno - node.lineno + 1} lines)")
    assert too_long == []
