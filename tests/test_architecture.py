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
