"""One input instead of many: a Function's inputs packed into a single dense vector.

A call from Python pays per input (a buffer copy each); a kernel called on a control tick with a
dozen small inputs spends more time filling them than computing. :func:`packed_inputs` wraps a
Function so that every input is one slice of a single column vector, in order, each input's
entries column-major (casadi's own layout), so the caller writes one flat list.
"""

from __future__ import annotations

import casadi as ca


def packed_inputs(function: ca.Function, name: str | None = None) -> ca.Function:
    """``function`` with its inputs packed into one dense vector ``packed`` (sum of their sizes,
    in input order, each column-major); the outputs are the same. Dense inputs only."""
    sizes, parts = [], []
    for i in range(function.n_in()):
        sp = function.sparsity_in(i)
        if not sp.is_dense():
            raise ValueError(f"{function.name()}: input {function.name_in(i)!r} is sparse")
        sizes.append(sp.numel())
    z = ca.MX.sym("packed", sum(sizes))
    offset = 0
    for i, size in enumerate(sizes):
        shape = function.sparsity_in(i).shape
        parts.append(ca.reshape(z[offset:offset + size], shape[0], shape[1]))
        offset += size
    return ca.Function(name or f"{function.name()}_packed", [z], function.call(parts), ["packed"],
                       list(function.name_out()))
