"""Compiling CasADi Functions: same numbers as the VM, an on-disk cache, a VM fallback."""

from __future__ import annotations

import subprocess
import sys
import warnings
from pathlib import Path

import casadi as ca
import numpy as np
import pytest

from tvdcm_ocp.codegen import (
    CodegenFallbackWarning,
    CodegenOptions,
    CompiledKernel,
    compile_function,
    generate_c,
)
from tvdcm_ocp.dynamics.horizon import dcm_com_horizon, omega_horizon, plan_horizon
from tvdcm_ocp.errors import CodegenError

N = 40
DT = 0.005


@pytest.fixture(scope="module")
def cache(tmp_path_factory):
    return CodegenOptions(cache_dir=tmp_path_factory.mktemp("codegen_cache"))


def _random_inputs(function: ca.Function, rng) -> list[np.ndarray]:
    """Admissible inputs: alpha^2 ~ g/0.85 +- 20 %, omega near sqrt(alpha^2), small dt."""
    values = []
    for i, name in enumerate(function.name_in()):
        shape = function.size_in(i)
        if name == "alpha2":
            v = 9.81 / 0.85 * (1.0 + 0.2 * rng.uniform(-1, 1, shape))
        elif name in ("omega", "omega_f"):
            v = np.sqrt(9.81 / 0.85) * (1.0 + 0.1 * rng.uniform(-1, 1, shape))
        elif name == "omega_dot":
            v = 0.5 * rng.uniform(-1, 1, shape)
        elif name == "dt":
            v = np.full(shape, DT)
        elif name == "mass":
            v = np.full(shape, 60.0 + 30 * rng.uniform())
        else:
            v = rng.uniform(-0.5, 0.5, shape)
        values.append(v)
    return values


@pytest.mark.parametrize("make", [omega_horizon, dcm_com_horizon, plan_horizon])
def test_compiled_horizon_functions_match_the_virtual_machine_to_1e_12(make, cache):
    function = make(N)
    compiled, info = compile_function(function, cache)
    assert info.mode == "compiled" and info.library.is_file()
    rng = np.random.default_rng(7)
    for _ in range(5):
        args = _random_inputs(function, rng)
        vm = function(*args)
        vm = vm if isinstance(vm, (list, tuple)) else [vm]
        cc = compiled(*args)
        cc = cc if isinstance(cc, (list, tuple)) else [cc]
        for a, b in zip(vm, cc):
            scale = max(1.0, float(np.max(np.abs(np.array(a)))))
            assert np.max(np.abs(np.array(a) - np.array(b))) <= 1e-12 * scale


def test_kernel_buffers_give_the_function_outputs_and_are_reused_across_calls(cache):
    function = plan_horizon(N)
    kernel = CompiledKernel.build(function, cache)
    rng = np.random.default_rng(3)
    first_args, second_args = _random_inputs(function, rng), _random_inputs(function, rng)
    first = kernel(*first_args, copy=True)
    views = kernel(*second_args)
    expected = function(*second_args)
    for view, ref in zip(views, expected):
        np.testing.assert_allclose(view, np.array(ref), rtol=0, atol=1e-12)
    # the returned arrays are the kernel's own buffers: the next call overwrites them
    again = kernel(*first_args)
    assert all(a is b for a, b in zip(views, again))
    for a, b in zip(again, first):
        np.testing.assert_array_equal(a, b)


def test_kernel_accepts_inputs_by_name_and_flat_vectors(cache):
    function = dcm_com_horizon(N)
    kernel = CompiledKernel.build(function, cache)
    args = _random_inputs(function, np.random.default_rng(5))
    by_name = dict(zip(function.name_in(), args))
    by_name["xi_f"] = by_name["xi_f"].ravel()  # (3,) for a (3, 1) input
    outs = kernel(copy=True, **by_name)
    for out, ref in zip(outs, function(*args)):
        np.testing.assert_allclose(out, np.array(ref), rtol=0, atol=1e-12)
    with pytest.raises(TypeError, match="no input 'xi'"):
        kernel(xi=np.zeros(3))


def test_kernel_scatters_sparse_outputs_into_dense_arrays(cache):
    x = ca.MX.sym("x", 3)
    function = ca.Function("sparse_out", [x], [ca.diag(x)], ["x"], ["d"])
    (d,) = CompiledKernel.build(function, cache)(np.array([1.0, 2.0, 3.0]))
    np.testing.assert_array_equal(d, np.diag([1.0, 2.0, 3.0]))


def test_cache_reuses_an_unchanged_kernel_without_running_the_compiler(cache):
    function = omega_horizon(N)
    _, first = compile_function(function, cache)
    mtime = first.library.stat().st_mtime_ns
    _, second = compile_function(function, cache)
    assert second.built is False
    assert second.library == first.library and second.library.stat().st_mtime_ns == mtime


def test_cache_rebuilds_when_the_kernel_or_the_flags_change(tmp_path):
    options = CodegenOptions(cache_dir=tmp_path)
    x = ca.MX.sym("x")
    twice, thrice = (ca.Function("scale", [x], [k * x]) for k in (2.0, 3.0))
    f2, i2 = compile_function(twice, options)
    f3, i3 = compile_function(thrice, options)
    assert i2.built and i3.built and i2.key != i3.key
    assert float(f2(1.5)) == 3.0 and float(f3(1.5)) == 4.5
    _, again = compile_function(twice, options)
    assert not again.built
    _, flagged = compile_function(twice, CodegenOptions(cache_dir=tmp_path, flags=("-O1", "-fPIC", "-shared")))
    assert flagged.built and flagged.key != i2.key


_BUILD_IN_SUBPROCESS = """
import sys, casadi as ca
from tvdcm_ocp.codegen import CodegenOptions, compile_function
x = ca.MX.sym("x", 2)
_, info = compile_function(ca.Function("damaged", [x], [ca.sin(x) + 1.0]), CodegenOptions(cache_dir=sys.argv[1]))
print(info.library)
"""


@pytest.mark.parametrize("damage", ["corrupt", "truncate", "delete"])
def test_cache_rebuilds_a_damaged_or_missing_library(tmp_path, damage):
    # Built by another process (as a cache is in practice): a library mapped into this process
    # must never be overwritten in place, so the damage is done to a file nobody has loaded.
    out = subprocess.run([sys.executable, "-c", _BUILD_IN_SUBPROCESS, str(tmp_path)],
                         capture_output=True, text=True, check=True, cwd=Path(__file__).parents[1])
    library = Path(out.stdout.strip().splitlines()[-1])
    if damage == "corrupt":
        library.write_bytes(b"\x7fELF this is not a shared library")
    elif damage == "truncate":
        data = library.read_bytes()
        library.write_bytes(data[: len(data) // 2])
    else:
        library.unlink()
    x = ca.MX.sym("x", 2)
    function = ca.Function("damaged", [x], [ca.sin(x) + 1.0])
    compiled, again = compile_function(function, CodegenOptions(cache_dir=tmp_path))
    assert again.built and again.library == library
    np.testing.assert_allclose(np.array(compiled([0.3, -1.2])).ravel(), np.sin([0.3, -1.2]) + 1.0, atol=1e-15)
    _, reused = compile_function(function, CodegenOptions(cache_dir=tmp_path))
    assert not reused.built


def test_missing_compiler_falls_back_to_the_vm_with_a_single_warning(tmp_path):
    options = CodegenOptions(compiler=str(tmp_path / "no-such-cc"), cache_dir=tmp_path)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        k1 = CompiledKernel.build(omega_horizon(N), options)
        k2 = CompiledKernel.build(dcm_com_horizon(N), options)
    fallbacks = [w for w in caught if issubclass(w.category, CodegenFallbackWarning)]
    assert len(fallbacks) == 1
    assert "no-such-cc" in str(fallbacks[0].message) and "virtual machine" in str(fallbacks[0].message)
    assert k1.info.mode == "vm" and k2.info.mode == "vm"
    assert not list(tmp_path.glob("*/*.so"))
    args = _random_inputs(omega_horizon(N), np.random.default_rng(1))
    for out, ref in zip(k1(*args), omega_horizon(N)(*args)):
        np.testing.assert_array_equal(out, np.array(ref))


def test_a_failing_compiler_raises_codegen_error_with_its_output(tmp_path):
    options = CodegenOptions(cache_dir=tmp_path, flags=("-fPIC", "-shared", "--no-such-flag-xyz"))
    x = ca.MX.sym("x")
    with pytest.raises(CodegenError, match="no-such-flag-xyz"):
        compile_function(ca.Function("bad_flags", [x], [x]), options)


def test_vm_mode_never_compiles(tmp_path):
    function = omega_horizon(N)
    same, info = compile_function(function, CodegenOptions(mode="vm", cache_dir=tmp_path))
    assert same is function and info.mode == "vm" and not any(tmp_path.iterdir())


def test_options_reject_unknown_modes_and_string_flags():
    with pytest.raises(ValueError, match="mode"):
        CodegenOptions(mode="jit")
    with pytest.raises(ValueError, match="flags"):
        CodegenOptions(flags="-O2 -shared")


def test_generated_horizon_source_stays_a_loop_not_an_unrolled_expression():
    small, large = len(generate_c(omega_horizon(100))), len(generate_c(omega_horizon(1000)))
    # an unrolled recursion grows ~10x with 10x the samples; loops only grow by index tables
    assert large < 5 * small, (small, large)


def test_backend_config_selects_the_mode_only_and_refuses_a_compiler_flags_or_cache_folder():
    from tvdcm_ocp.errors import ConfigError
    from tvdcm_ocp.experiments.codegen_config import backend_from_config
    from tvdcm_ocp.experiments.schema import Section

    backend, options = backend_from_config(Section({"backend": "compiled"}, "planner"))
    assert backend == "compiled" and options == CodegenOptions("compiled")
    assert backend_from_config(Section({"backend": "vm"}, "planner"))[1].mode == "vm"
    with pytest.raises(ConfigError, match="planner.backend"):
        backend_from_config(Section({"backend": "jit"}, "planner"))
    for key, hint in (("compiler", "TVDCM_CC"), ("flags", "TVDCM_CC"), ("cache_dir", "--cache-dir")):
        with pytest.raises(ConfigError, match=rf"^planner\.codegen\.{key}: .*{hint}") as raised:
            backend_from_config(Section({"backend": "compiled", "codegen": {key: "/bin/sh"}}, "planner"))
        assert "\n" not in str(raised.value)
    with pytest.raises(ConfigError, match="planner.codegen.optimise"):
        backend_from_config(Section({"backend": "compiled", "codegen": {"optimise": True}}, "planner"))


def test_a_function_casadi_cannot_generate_raises_a_clear_codegen_error(tmp_path):
    h, a = ca.Sparsity.dense(2, 2), ca.Sparsity.dense(1, 2)
    solver = ca.conic("qp_qpoases", "qpoases", {"h": h, "a": a}, {"printLevel": "none"})
    with pytest.raises(CodegenError, match="cannot generate C for QpoasesInterface"):
        compile_function(solver, CodegenOptions(cache_dir=tmp_path))


def test_compiled_daqp_qp_solves_like_the_vm(tmp_path):
    from tvdcm_ocp.codegen import bundled_solver_flags

    rng = np.random.default_rng(2)
    m = rng.uniform(-1, 1, (6, 6))
    h = ca.DM(m @ m.T + 6 * np.eye(6))
    a = ca.DM(rng.uniform(-1, 1, (4, 6)))
    solver = ca.conic("qp_daqp", "daqp", {"h": h.sparsity(), "a": a.sparsity()})
    args = dict(h=h, g=rng.uniform(-1, 1, 6), a=a, lba=-np.inf, uba=0.1 * np.ones(4), lbx=-1.0, ubx=1.0)
    compiled, info = compile_function(solver, CodegenOptions(cache_dir=tmp_path,
                                                             link_flags=bundled_solver_flags("daqp")))
    assert info.mode == "compiled"
    np.testing.assert_allclose(np.array(compiled(**args)["x"]), np.array(solver(**args)["x"]), rtol=0, atol=1e-12)
