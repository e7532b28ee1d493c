"""A kernel cached by what it is made of: on a hit its graph is never built and the loaded library
computes what the graph does; other parts, flags or generator sources build a new one; a damaged
library is rebuilt; the whole-body QP's assembly found this way is the one built from its graph."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import casadi as ca
import numpy as np
import pytest

from tvdcm_ocp.codegen import CodegenOptions, compile_function
from tvdcm_ocp.codegen.build import compile_keyed
from tvdcm_ocp.errors import CodegenError


def _maker(scale: float, calls: list):
    def make() -> ca.Function:
        calls.append(scale)
        x = ca.MX.sym("x", 3)
        return ca.Function("keyed", [x], [scale * ca.sin(x) + x[0] * x[2]], ["x"], ["y"])
    return make


def test_a_hit_loads_the_library_without_building_the_graph(tmp_path):
    options, calls = CodegenOptions(cache_dir=tmp_path), []
    first, info = compile_keyed("keyed", {"scale": 2.0, "generator": "abc"}, _maker(2.0, calls), options)
    assert info.built and calls == [2.0]
    again, reused = compile_keyed("keyed", {"scale": 2.0, "generator": "abc"}, _maker(2.0, calls), options)
    assert not reused.built and calls == [2.0] and reused.library == info.library
    x = np.array([0.3, -1.1, 0.7])
    truth = 2.0 * np.sin(x) + x[0] * x[2]
    np.testing.assert_allclose(np.array(again(x)).ravel(), truth, rtol=0, atol=1e-15)
    assert again.name_in() == ["x"] and again.name_out() == ["y"]


@pytest.mark.parametrize("change", ["parts", "generator", "flags"])
def test_other_parts_generator_sources_or_flags_build_a_new_library(tmp_path, change):
    calls = []
    base = CodegenOptions(cache_dir=tmp_path)
    _, first = compile_keyed("keyed", {"scale": 2.0, "generator": "abc"}, _maker(2.0, calls), base)
    parts = {"scale": 3.0 if change == "parts" else 2.0, "generator": "abd" if change == "generator" else "abc"}
    options = CodegenOptions(cache_dir=tmp_path, flags=("-O1", "-fPIC", "-shared")) if change == "flags" else base
    _, second = compile_keyed("keyed", parts, _maker(parts["scale"], calls), options)
    assert second.built and second.key != first.key and len(calls) == 2


_BUILD_IN_SUBPROCESS = """
import sys, casadi as ca
from tvdcm_ocp.codegen import CodegenOptions
from tvdcm_ocp.codegen.build import compile_keyed
x = ca.MX.sym("x", 3)
make = lambda: ca.Function("keyed", [x], [ca.sin(x) + x[0] * x[2]], ["x"], ["y"])
print(compile_keyed("keyed", {"v": 1}, make, CodegenOptions(cache_dir=sys.argv[1]))[1].library)
"""


def test_a_damaged_library_is_rebuilt(tmp_path):
    # built by another process: a library mapped into this one must never be overwritten in place
    out = subprocess.run([sys.executable, "-c", _BUILD_IN_SUBPROCESS, str(tmp_path)], capture_output=True, text=True,
                         check=True, cwd=Path(__file__).parents[1])
    library = Path(out.stdout.strip().splitlines()[-1])
    library.write_bytes(b"\x7fELF not a library")
    calls = []
    f, again = compile_keyed("keyed", {"v": 1}, _maker(1.0, calls), CodegenOptions(cache_dir=tmp_path))
    assert again.built and again.library == library and calls == [1.0]
    np.testing.assert_allclose(np.array(f([0.5, 0.0, 2.0])).ravel(), np.sin([0.5, 0.0, 2.0]) + 1.0, atol=1e-15)


def test_a_graph_named_otherwise_is_refused_and_vm_mode_returns_the_graph(tmp_path):
    with pytest.raises(CodegenError, match="named 'keyed'"):
        compile_keyed("other", {"v": 1}, _maker(1.0, []), CodegenOptions(cache_dir=tmp_path))
    calls = []
    f, info = compile_keyed("keyed", {"v": 1}, _maker(1.0, calls), CodegenOptions(mode="vm", cache_dir=tmp_path))
    assert info.mode == "vm" and calls == [1.0] and isinstance(f, ca.Function)


def test_the_whole_body_assembly_found_by_its_parts_is_the_one_built_from_its_graph(tmp_path):
    from tvdcm_ocp.control.wbc import assembly as asm
    from tvdcm_ocp.control.wbc import compiled_assembly
    from tvdcm_ocp.control.wbc.problem import RobotTerms
    from tvdcm_ocp.robot.talos import load_talos

    robot = load_talos()
    terms = RobotTerms(robot)
    options = CodegenOptions(cache_dir=tmp_path, flags=("-O1", "-fPIC", "-shared"))
    compiled_assembly._KERNELS.clear()
    keyed, info, _ = compiled_assembly._kernels(terms, robot.model, robot.nu, True, options)
    assert info.built
    compiled_assembly._KERNELS.clear()
    hit, again, _ = compiled_assembly._kernels(terms, robot.model, robot.nu, True, options)
    assert not again.built and again.library == info.library
    supports = [list(asm.supporting_dofs(robot.model, f)) for f in terms.frame_ids]
    graph = asm.assembly_function(terms.nv, robot.nu, supports, terms.corners_local,
                                  asm.mass_matrix_pattern(robot.model), ldp=True)
    reference, _ = compile_function(graph, options)  # keyed by its C source, as before
    rng = np.random.default_rng(0)
    args = [ca.DM(graph.sparsity_in(i), rng.uniform(-1, 1, graph.nnz_in(i))) for i in range(graph.n_in())]
    for i in range(graph.n_out()):
        assert hit.sparsity_out(i) == graph.sparsity_out(i)
    for got, want in zip(hit.call(args), reference.call(args)):
        np.testing.assert_array_equal(np.array(got), np.array(want))
    compiled_assembly._KERNELS.clear()


def test_the_whole_body_kernels_key_covers_every_toolbox_module_their_graph_is_built_from():
    """A cached library is found without building its graph: a module assembly.py imports that is
    missing from the digest would let an edit to it load a stale library."""
    import ast
    from pathlib import Path

    import tvdcm_ocp
    from tvdcm_ocp.control.wbc import assembly, compiled_assembly

    tree = ast.parse(Path(assembly.__file__).read_text())
    imported = {node.module for node in ast.walk(tree) if isinstance(node, ast.ImportFrom) and node.module
                and node.module.startswith("tvdcm_ocp")}
    root = Path(tvdcm_ocp.__file__).parent.parent
    files = {str(root / (m.replace(".", "/") + ".py")) for m in imported} | {assembly.__file__}
    assert files <= {str(Path(f)) for f in compiled_assembly.GENERATOR_SOURCES}
