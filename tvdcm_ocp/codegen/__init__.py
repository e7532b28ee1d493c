"""Compile any ``casadi.Function`` to C, cache the shared library, call it with low overhead.

This layer knows nothing of walking: it takes Functions and returns Functions.

- :class:`CodegenOptions`: compiled or VM, compiler, flags, cache directory.
- :func:`compile_function`: Function -> (``casadi.external`` Function, :class:`BuildInfo`).
- :class:`CompiledKernel`: preallocated-buffer call path on numpy arrays.
- :func:`packed_inputs`: a Function's inputs as one vector (one copy per call, not one per input).
- :func:`generate_c`: the C source of a Function.
- :func:`build_library`: C sources -> cached shared library, keyed by what they are made from
  (no source generated on a hit).
"""

from tvdcm_ocp.codegen.build import BuildInfo, CodegenFallbackWarning, build_library, compile_function, generate_c
from tvdcm_ocp.codegen.cache import default_cache_dir, sources_digest
from tvdcm_ocp.codegen.kernel import CompiledKernel
from tvdcm_ocp.codegen.options import DEFAULT_FLAGS, NATIVE_FLAGS, CodegenOptions, bundled_solver_flags
from tvdcm_ocp.codegen.packing import packed_inputs

__all__ = [
    "BuildInfo",
    "CodegenFallbackWarning",
    "CodegenOptions",
    "CompiledKernel",
    "build_library",
    "DEFAULT_FLAGS",
    "NATIVE_FLAGS",
    "bundled_solver_flags",
    "compile_function",
    "default_cache_dir",
    "generate_c",
    "packed_inputs",
    "sources_digest",
]
