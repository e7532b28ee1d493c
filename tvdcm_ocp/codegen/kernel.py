"""A low-overhead Python call path for a (compiled or VM) CasADi Function.

``Function.__call__`` with numpy arguments converts every input to a DM and every output back
(tens of µs for plan-sized arrays). :class:`CompiledKernel` binds preallocated numpy arrays to a
``casadi.FunctionBuffer`` once, so a call is: copy the inputs into their buffers, run, return the
output arrays.
"""

from __future__ import annotations

from typing import Mapping

import casadi as ca
import numpy as np

from tvdcm_ocp.codegen.build import BuildInfo, compile_function
from tvdcm_ocp.codegen.options import CodegenOptions
from tvdcm_ocp.errors import CodegenError


def _column_major_view(flat: np.ndarray, shape: tuple[int, int]) -> np.ndarray:
    """(rows, cols) array sharing memory with ``flat`` in CasADi's column-major order."""
    rows, cols = shape
    return flat.reshape(cols, rows).T


class CompiledKernel:
    """Call a CasADi Function on numpy arrays without per-call conversion.

    Example::

        kernel = CompiledKernel.build(plan_horizon(1200), CodegenOptions())
        omega, omega_dot, vrp, *_ = kernel(alpha2, ecmp, omega_f, xi_f, x0, mass, dt)

    Inputs may be given positionally or by name; each is broadcast into its dense (rows, cols)
    buffer. Outputs are dense (rows, cols) arrays **owned by the kernel and overwritten by the
    next call**; pass ``copy=True`` (or copy them) to keep them.

    Attributes:
        function: the Function evaluated (``casadi.external`` in compiled mode).
        info: how it was built (:class:`~tvdcm_ocp.codegen.build.BuildInfo`).
        inputs: dense input buffers (rows, cols), writable: filling them and calling
            :meth:`evaluate` skips even the input copy.
        outputs: dense output arrays (rows, cols).
    """

    def __init__(self, function: ca.Function, info: BuildInfo | None = None):
        self.function = function
        self.info = info if info is not None else BuildInfo(function.name(), "vm")
        self.names_in = tuple(function.name_in())
        self.names_out = tuple(function.name_out())
        self._index_in = {n: i for i, n in enumerate(self.names_in)}
        self._buffer, self._run = function.buffer()
        self._flat_in, self.inputs = [], []
        for i in range(function.n_in()):
            sp = function.sparsity_in(i)
            if not sp.is_dense():
                raise CodegenError(f"{function.name()}: input {self.names_in[i]!r} is sparse; "
                                   "CompiledKernel needs dense inputs")
            flat = np.zeros(sp.nnz())
            self._buffer.set_arg(i, memoryview(flat))
            self._flat_in.append(flat)
            self.inputs.append(_column_major_view(flat, sp.shape))
        self._flat_out, self.outputs, self._scatter = [], [], []
        for i in range(function.n_out()):
            sp = function.sparsity_out(i)
            flat = np.zeros(sp.nnz())
            self._buffer.set_res(i, memoryview(flat))
            self._flat_out.append(flat)
            if sp.is_dense():
                self.outputs.append(_column_major_view(flat, sp.shape))
                self._scatter.append(None)
            else:  # structural zeros stay zero; nonzeros are scattered after each call
                dense = np.zeros(sp.shape)
                rows, cols = np.array(sp.get_triplet()[0]), np.array(sp.get_triplet()[1])
                self.outputs.append(dense)
                self._scatter.append((rows, cols))
        self._sparse_out = any(s is not None for s in self._scatter)
        self._outputs = tuple(self.outputs)

    @classmethod
    def build(cls, function: ca.Function, options: CodegenOptions = CodegenOptions()) -> "CompiledKernel":
        """Compile (or load from cache, or fall back to the VM) and wrap ``function``."""
        fn, info = compile_function(function, options)
        return cls(fn, info)

    def evaluate(self) -> tuple[np.ndarray, ...]:
        """Run on the current contents of :attr:`inputs`; returns :attr:`outputs`."""
        self._run()
        if self._buffer.ret() != 0:
            raise CodegenError(f"{self.function.name()} returned error code {self._buffer.ret()}")
        if self._sparse_out:
            for out, flat, scatter in zip(self.outputs, self._flat_out, self._scatter):
                if scatter is not None:
                    out[scatter] = flat
        return self._outputs

    def _set(self, i: int, value) -> None:
        buf = self.inputs[i]
        if isinstance(value, np.ndarray) and value.ndim == 1 and 1 in buf.shape:
            self._flat_in[i][:] = value  # a vector's column-major nonzeros are the vector
        elif isinstance(value, (list, tuple)) and 1 in buf.shape:
            self._flat_in[i][:] = value
        else:
            buf[...] = value

    def __call__(self, *args, copy: bool = False, **kwargs) -> tuple[np.ndarray, ...]:
        if len(args) > len(self.inputs):
            raise TypeError(f"{self.function.name()} takes {len(self.inputs)} inputs, got {len(args)}")
        for i, value in enumerate(args):
            self._set(i, value)
        for key, value in kwargs.items():
            if key not in self._index_in:
                raise TypeError(f"{self.function.name()} has no input {key!r}; inputs: {self.names_in}")
            self._set(self._index_in[key], value)
        outs = self.evaluate()
        return tuple(o.copy() for o in outs) if copy else outs

    def as_dict(self, outputs: tuple[np.ndarray, ...] | None = None) -> Mapping[str, np.ndarray]:
        """Outputs (default: the current ones) by name."""
        return dict(zip(self.names_out, self.outputs if outputs is None else outputs))

    def __repr__(self) -> str:
        return f"CompiledKernel({self.function.name()!r}, mode={self.info.mode!r})"
