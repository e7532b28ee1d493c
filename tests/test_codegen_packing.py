"""packed_inputs: one vector in, the same outputs as the Function it wraps."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from tvdcm_ocp.codegen import CodegenOptions, CompiledKernel, packed_inputs


def _function() -> ca.Function:
    a, b, c = ca.MX.sym("a", 2, 3), ca.MX.sym("b", 2), ca.MX.sym("c")
    return ca.Function("f", [a, b, c], [a.T @ b * c, ca.sum1(ca.sum2(a)) + c], ["a", "b", "c"], ["y", "s"])


def test_packed_function_returns_the_same_numbers_from_inputs_laid_out_column_major_in_order():
    rng = np.random.default_rng(3)
    a, b, c = rng.normal(size=(2, 3)), rng.normal(size=2), float(rng.normal())
    f, g = _function(), packed_inputs(_function())
    assert g.name_in() == ["packed"] and g.name_out() == ["y", "s"] and g.size1_in(0) == 9
    for expected, got in zip(f(a, b, c), g(np.concatenate([a.ravel(order="F"), b, [c]]))):
        np.testing.assert_array_equal(np.array(got), np.array(expected))


def test_compiled_packed_kernel_takes_one_flat_list(tmp_path):
    rng = np.random.default_rng(4)
    a, b, c = rng.normal(size=(2, 3)), rng.normal(size=2), float(rng.normal())
    kernel = CompiledKernel.build(packed_inputs(_function()), CodegenOptions(cache_dir=tmp_path))
    y, s = kernel([*a.ravel(order="F"), *b, c])
    np.testing.assert_allclose(y.ravel(), a.T @ b * c, rtol=1e-15)
    assert s[0, 0] == pytest.approx(a.sum() + c, rel=1e-15)


def test_packed_inputs_refuses_a_sparse_input():
    x = ca.MX.sym("x", ca.Sparsity.diag(3))
    with pytest.raises(ValueError, match="sparse"):
        packed_inputs(ca.Function("g", [x], [ca.sum1(x)]))
