"""The work of ``plan_horizon`` as compiled C called in place from Python (ctypes).

:func:`tvdcm_ocp.dynamics.horizon.plan_horizon` maps the references (alpha^2, eCMP on n samples)
and the boundary conditions (omega_f, xi_f, the initial CoM) to omega, the VRP, the DCM and the
CoM with its rates and the force. :class:`CompiledHorizon` computes the same with the block
stages of :func:`~tvdcm_ocp.planning.pipeline_casadi.horizon_stages` and a small C driver that
hands them pointers into the caller's numpy arrays: one ctypes call, no copies, no CasADi call
overhead. The library is cached under a key of its own inputs (n, block, generator digest, CasADi,
compiler, flags), like the compiled planner's.

Example::

    horizon = CompiledHorizon(1201)
    out = horizon(alpha2, ecmp, omega_f, xi_f, com0, mass, dt)   # dict of arrays
"""

from __future__ import annotations

import ctypes
import dataclasses
from pathlib import Path

import casadi as ca
import numpy as np

from tvdcm_ocp.codegen import DEFAULT_FLAGS, CodegenOptions, build_library, sources_digest
from tvdcm_ocp.compiled.planner import _PACKAGE, PLANNER_FLAGS
from tvdcm_ocp.errors import CodegenError, ConfigError
from tvdcm_ocp.planning.pipeline_casadi import C_BLOCK

OUTPUTS = ("omega", "omega_dot", "vrp", "dcm", "dcm_dot", "com", "com_dot", "com_ddot", "force")
GENERATOR_SOURCES = (Path(__file__),) + tuple(_PACKAGE / p for p in (
    "planning/pipeline_casadi.py", "dynamics/symbolic.py", "compiled/c_sources.py"))

_DRIVER = r"""/* tvdcm_horizon.c - plan_horizon's work: reverse omega/DCM, forward CoM (generated). */
#include <string.h>
#include "tvdcm_horizon_kernel.h"
#define N @N@
#define B @BLOCK@
#define CALL(f) do { if (f(arg, res, iw, w, 0)) return 1; } while (0)
/* in: alpha2 (N), ecmp (N x 3), omega_f, xi_f (3), com0 (3), mass, dt;
 * out: omega, omega_dot (N), vrp, dcm, dcm_dot, com, com_dot, com_ddot, force (N x 3 each). */
int tvdcm_horizon(const double* alpha2, const double* ecmp, const double* bc, double* out) {
  const double* arg[@SZ_ARG@];
  double* res[@SZ_RES@];
  casadi_int iw[@SZ_IW@ + 1];
  double w[@SZ_W@ + 1];
  double state[2][9], com_state[2][7];
  double *omega = out, *omega_dot = out + N, *vrp = out + 2 * N, *dcm = out + 5 * N, *dcm_dot = out + 8 * N;
  double *com = out + 11 * N, *com_dot = out + 14 * N, *com_ddot = out + 17 * N, *force = out + 20 * N;
  const double *omega_f = bc, *xi_f = bc + 1, *com0 = bc + 4, *mass = bc + 7, *dt = bc + 8;
  int hi, k0, lo, len, cur = 0;
  omega[N - 1] = *omega_f;
  memcpy(dcm + 3 * (N - 1), xi_f, 3 * sizeof(double));
  arg[0] = omega_f; arg[1] = alpha2 + N - 1; arg[2] = ecmp + 3 * (N - 1); arg[3] = xi_f;
  res[0] = state[0]; res[1] = omega_dot + N - 1; res[2] = vrp + 3 * (N - 1); res[3] = dcm_dot + 3 * (N - 1);
  CALL(tvdcm_horizon_terminal);
  for (hi = N - 1; hi > 0; hi = k0, cur = !cur) {
    len = hi >= B ? B : 1;
    k0 = hi - len;
    arg[0] = state[cur]; arg[1] = ecmp + 3 * k0; arg[2] = alpha2 + k0; arg[3] = dt;
    res[0] = state[!cur]; res[1] = omega + k0; res[2] = omega_dot + k0; res[3] = dcm + 3 * k0;
    res[4] = vrp + 3 * k0; res[5] = dcm_dot + 3 * k0;
    if (len == B) CALL(tvdcm_horizon_reverse_b@BLOCK@); else CALL(tvdcm_horizon_reverse_b1);
  }
  cur = 0;
  memcpy(com, com0, 3 * sizeof(double));
  memcpy(com_state[0], com0, 3 * sizeof(double));
  memcpy(com_state[0] + 3, dcm, 3 * sizeof(double));
  com_state[0][6] = omega[0];
  for (lo = 0; lo < N - 1; lo += len, cur = !cur) {
    len = N - 1 - lo >= B ? B : 1;
    arg[0] = com_state[cur]; arg[1] = omega + lo + 1; arg[2] = dcm + 3 * (lo + 1); arg[3] = vrp + 3 * lo;
    arg[4] = dcm + 3 * lo; arg[5] = omega + lo; arg[6] = omega_dot + lo; arg[7] = dt; arg[8] = mass;
    res[0] = com_state[!cur]; res[1] = com + 3 * (lo + 1); res[2] = com_dot + 3 * lo; res[3] = com_ddot + 3 * lo;
    res[4] = force + 3 * lo;
    if (len == B) CALL(tvdcm_forward_b@BLOCK@); else CALL(tvdcm_forward_b1);
  }
  arg[0] = vrp + 3 * (N - 1); arg[1] = dcm + 3 * (N - 1); arg[2] = com + 3 * (N - 1); arg[3] = omega + N - 1;
  arg[4] = omega_dot + N - 1; arg[5] = mass;
  res[0] = com_dot + 3 * (N - 1); res[1] = com_ddot + 3 * (N - 1); res[2] = force + 3 * (N - 1);
  CALL(tvdcm_outputs_b1);
  return 0;
}
"""


def _write(n: int, folder: Path) -> list[Path]:
    from tvdcm_ocp.compiled.c_sources import patch_generated
    from tvdcm_ocp.planning.pipeline_casadi import horizon_stages

    stages = horizon_stages(C_BLOCK)
    gen = ca.CodeGenerator("tvdcm_horizon_kernel.c", {"with_header": True, "casadi_real": "double"})
    for function in stages.values():
        gen.add(function)
    gen.generate(str(folder) + "/")
    kernel = folder / "tvdcm_horizon_kernel.c"
    kernel.write_text(patch_generated(kernel.read_text()))
    size = {what: max(getattr(f, what)() for f in stages.values()) for what in ("sz_arg", "sz_res", "sz_iw", "sz_w")}
    driver = _DRIVER.replace("@N@", str(n)).replace("@BLOCK@", str(C_BLOCK))
    for what, value in size.items():
        driver = driver.replace(f"@{what.upper()}@", str(value))
    (folder / "tvdcm_horizon.c").write_text(driver)
    return [kernel, folder / "tvdcm_horizon.c"]


class CompiledHorizon:
    """``plan_horizon``'s work on n samples by compiled C, called in place on numpy arrays.

    Attributes:
        n: samples; info: the :class:`~tvdcm_ocp.codegen.BuildInfo` of the library.
    """

    def __init__(self, n: int, options: CodegenOptions = CodegenOptions()):
        if int(n) != n or n < 3:
            raise ConfigError("samples", f"must be an integer >= 3, got {n}")
        self.n = int(n)
        if options.flags == DEFAULT_FLAGS:
            options = dataclasses.replace(options, flags=PLANNER_FLAGS)
        parts = {"kind": "tvdcm_horizon", "n": self.n, "block": C_BLOCK, "generator": sources_digest(GENERATOR_SOURCES)}
        self.info = build_library("tvdcm_horizon", parts, lambda folder: _write(self.n, folder), options)
        if self.info.mode != "compiled":
            raise CodegenError("CompiledHorizon needs a C compiler")
        lib = ctypes.CDLL(str(self.info.library))
        self._call = lib.tvdcm_horizon
        self._call.restype = ctypes.c_int
        self._call.argtypes = [ctypes.c_void_p] * 4
        self._bc = np.zeros(9)  # omega_f, xi_f (3), com0 (3), mass, dt
        self._bc_ptr = self._bc.ctypes.data
        self._lib = lib

    def __call__(self, alpha2, ecmp, omega_f: float, xi_f, com0, mass: float, dt: float) -> dict[str, np.ndarray]:
        """alpha2 (n,) [1/s^2], ecmp (n, 3) [m] C-contiguous float64; omega_f [1/s]; xi_f, com0 (3,)
        [m]; mass [kg]; dt [s] -> omega, omega_dot (n,); vrp, dcm, dcm_dot, com, com_dot, com_ddot,
        force (n, 3) in fresh arrays (of one buffer)."""
        n = self.n
        alpha2 = np.ascontiguousarray(alpha2, dtype=float)
        ecmp = np.ascontiguousarray(ecmp, dtype=float)
        if alpha2.shape != (n,) or ecmp.shape != (n, 3):
            raise ConfigError("samples", f"expects alpha2 ({n},) and ecmp ({n}, 3), got {alpha2.shape}, {ecmp.shape}")
        bc = self._bc
        bc[0] = omega_f
        bc[1:4] = xi_f
        bc[4:7] = com0
        bc[7] = mass
        bc[8] = dt
        out = np.empty(23 * n)
        if self._call(alpha2.ctypes.data, ecmp.ctypes.data, self._bc_ptr, out.ctypes.data):
            raise CodegenError("tvdcm_horizon: a generated stage failed")
        omega, omega_dot = out[:2 * n].reshape(2, n)
        vectors = out[2 * n:].reshape(7, n, 3)
        return {"omega": omega, "omega_dot": omega_dot, **dict(zip(OUTPUTS[2:], vectors))}
