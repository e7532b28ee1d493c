"""Generate C for any ``casadi.Function``, compile it once, load it with ``casadi.external``.

Nothing here knows what the Function computes. The cache key hashes the generated source, the
compiler identity, the flags and the CasADi version, so editing a kernel or the flags builds a
new library while an unchanged kernel reuses the one on disk. A library whose recorded SHA-256
does not match (corrupted, truncated) or that is missing is rebuilt. Libraries are written to and
loaded from the program's own cache folder only, checked before each load
(:mod:`tvdcm_ocp.codegen.trust`: this user's, private, no links).
"""

from __future__ import annotations

import json
import os
import re
import time
import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Mapping, Sequence

import casadi as ca

from tvdcm_ocp.codegen.cache import cache_key, default_cache_dir, file_digest, inputs_key
from tvdcm_ocp.codegen.compiler import compile_shared, compiler_identity, compiler_name, resolve_compiler
from tvdcm_ocp.codegen.options import CodegenOptions
from tvdcm_ocp.codegen.trust import check_library, private_folder
from tvdcm_ocp.errors import CodegenError

CODEGEN_OPTIONS = {"with_header": False, "casadi_real": "double"}


class CodegenFallbackWarning(UserWarning):
    """No C compiler: kernels run on CasADi's virtual machine instead (slower, same results)."""


_WARNED: set[str] = set()  # compilers already reported missing: one warning per process each


@dataclass(frozen=True)
class BuildInfo:
    """What :func:`compile_function` did.

    Attributes:
        name: Function name (also the C symbol prefix).
        mode: ``"compiled"`` or ``"vm"`` (requested, or fallen back to).
        built: True if the compiler ran in this call, False if the cache was reused.
        library: path of the shared library (None in VM mode).
        source: path of the generated C file (None in VM mode).
        source_bytes: size of the generated C source [bytes] (0 in VM mode).
        compile_seconds: compiler wall time of this call [s] (0 when reused).
        key: cache key ('' in VM mode).
    """

    name: str
    mode: str
    built: bool = False
    library: Path | None = None
    source: Path | None = None
    source_bytes: int = 0
    compile_seconds: float = 0.0
    key: str = ""


def generate_c(function: ca.Function) -> str:
    """The C source of ``function`` and everything it calls (mapaccum/map stay loops)."""
    gen = ca.CodeGenerator(function.name(), CODEGEN_OPTIONS)
    gen.add(function)
    return gen.dump()


def _load(name: str, library: Path, digest: str | None) -> ca.Function | None:
    if not library.is_file() or digest is None or file_digest(library) != digest:
        return None
    check_library(library)
    try:
        return ca.external(name, str(library))
    except RuntimeError:
        return None


def _warn_no_compiler(options: CodegenOptions) -> None:
    wanted = options.compiler or compiler_name()
    if wanted not in _WARNED:
        _WARNED.add(wanted)
        warnings.warn(
            f"tvdcm_ocp.codegen: C compiler {wanted!r} not found; running CasADi kernels on the "
            "virtual machine (same results, slower). Install a C compiler, name it in TVDCM_CC, or set "
            "planner.backend: vm to silence this.",
            CodegenFallbackWarning, stacklevel=3,
        )


def _recorded_digest(meta: Path) -> str | None:
    if not meta.is_file():
        return None
    try:
        return json.loads(meta.read_text()).get("sha256")
    except (OSError, ValueError):
        return None


def build_library(name: str, parts: Mapping, write_sources: Callable[[Path], Sequence[Path]],
                  options: CodegenOptions = CodegenOptions()) -> BuildInfo:
    """A shared library of C sources, cached under a key known before any source is generated.

    ``parts`` describes the library (sizes, options, :func:`~tvdcm_ocp.codegen.cache.sources_digest`
    of the generator's code); the key adds the compiler identity, the flags and the CasADi version
    (:func:`~tvdcm_ocp.codegen.cache.inputs_key`). On a hit nothing is generated: the library on
    disk (checked against its recorded SHA-256) is returned. On a miss ``write_sources(folder)``
    writes the sources into the cache folder and returns the C files to compile.

    Returns a :class:`BuildInfo` (``mode`` "vm" with no library when there is no compiler, after
    one :class:`CodegenFallbackWarning` per process and compiler; the caller falls back).

    Raises:
        CodegenError: the compiler failed or the cache directory is unusable.
    """
    if options.mode == "vm":
        return BuildInfo(name, "vm")
    compiler = resolve_compiler(options.compiler)
    if compiler is None:
        _warn_no_compiler(options)
        return BuildInfo(name, "vm")
    key = inputs_key(parts, compiler_identity(compiler), options.flags + ("--link",) + options.link_flags)
    folder = private_folder(options.cache_dir or default_cache_dir(), f"{name}-{key}")
    library, meta = folder / f"{name}.so", folder / "meta.json"
    digest = _recorded_digest(meta)
    if digest is not None and library.is_file() and file_digest(library) == digest:
        record = json.loads(meta.read_text())
        return BuildInfo(name, "compiled", built=False, library=check_library(library),
                         source=folder / record.get("source", ""),
                         source_bytes=int(record.get("source_bytes", 0)), key=key)
    try:
        sources = [Path(p) for p in write_sources(folder)]
    except OSError as exc:
        raise CodegenError(f"cannot write generated code under {folder}: {exc}") from None
    start = time.perf_counter()
    compile_shared(compiler, options.flags, sources, library, options.link_flags)
    seconds = time.perf_counter() - start
    source_bytes = sum(p.stat().st_size for p in sources)
    record = {"function": name, "sha256": file_digest(library), "compiler": compiler_identity(compiler),
              "flags": list(options.flags), "link_flags": list(options.link_flags), "casadi": ca.__version__,
              "compile_seconds": seconds, "parts": json.loads(json.dumps(parts, default=str)),
              "source": sources[0].name, "source_bytes": source_bytes}
    tmp_meta = meta.with_name(f".meta.{os.getpid()}.tmp")
    tmp_meta.write_text(json.dumps(record, indent=1))
    os.replace(tmp_meta, meta)
    return BuildInfo(name, "compiled", built=True, library=check_library(library), source=sources[0],
                     source_bytes=source_bytes,
                     compile_seconds=seconds, key=key)


def compile_keyed(name: str, parts: Mapping, make: Callable[[], ca.Function],
                  options: CodegenOptions = CodegenOptions()) -> tuple[ca.Function, BuildInfo]:
    """:func:`compile_function` of ``make()``, cached under a key known before the graph exists.

    ``parts`` describes the Function completely: its sizes and constants and the
    :func:`~tvdcm_ocp.codegen.cache.sources_digest` of the code that builds its graph (the key adds
    the compiler, the flags and the CasADi version, :func:`~tvdcm_ocp.codegen.cache.inputs_key`). On
    a hit the library is loaded and ``make`` never runs: a large graph costs more to build and to
    print as C (0.5 s for the whole-body QP's assembly) than its library takes to load. On a miss
    ``make()`` (a Function named ``name``) is generated, compiled and recorded under that key.
    """
    if options.mode == "vm":
        return make(), BuildInfo(name, "vm")
    compiler = resolve_compiler(options.compiler)
    if compiler is None:
        _warn_no_compiler(options)
        return make(), BuildInfo(name, "vm")
    key = inputs_key({"keyed": name, **parts}, compiler_identity(compiler),
                     options.flags + ("--link",) + options.link_flags)
    folder = private_folder(options.cache_dir or default_cache_dir(), f"{name}-{key}")
    source, library, meta = folder / f"{name}.c", folder / f"{name}.so", folder / "meta.json"
    loaded = _load(name, library, _recorded_digest(meta))
    info = dict(name=name, mode="compiled", library=library, source=source, key=key)
    if loaded is not None:
        return loaded, BuildInfo(built=False, source_bytes=source.stat().st_size if source.is_file() else 0, **info)
    function = make()
    if function.name() != name:
        raise CodegenError(f"compile_keyed({name!r}): make() returned a Function named {function.name()!r}")
    source_text = _generated_c(function)
    record = {"parts": json.loads(json.dumps(parts, default=str))}
    loaded, seconds = _build(name, compiler, options, source, library, meta, source_text, record)
    return loaded, BuildInfo(built=True, compile_seconds=seconds, source_bytes=len(source_text.encode()), **info)


def _generated_c(function: ca.Function) -> str:
    """CasADi's C for ``function``; CodegenError where CasADi cannot generate a part of it."""
    source_text = generate_c(function)
    unsupported = re.search(r"#error Code generation not supported for (\w+)", source_text)
    if unsupported:
        raise CodegenError(f"{function.name()}: CasADi cannot generate C for {unsupported.group(1)} "
                           "(evaluate it with mode 'vm')")
    return source_text


def _build(name: str, compiler, options: CodegenOptions, source: Path, library: Path, meta: Path,
           source_text: str, extra: dict) -> tuple[ca.Function, float]:
    """Write ``source_text``, compile it into ``library``, record meta.json (its digest, the compiler,
    the flags, ``extra``) and load it: (the Function, compile seconds). Each file is written atomically."""
    try:
        tmp_src = source.with_name(f".{source.name}.{os.getpid()}.tmp")
        tmp_src.write_text(source_text)
        os.replace(tmp_src, source)
    except OSError as exc:
        raise CodegenError(f"cannot write generated code under {source.parent}: {exc}") from None
    start = time.perf_counter()
    compile_shared(compiler, options.flags, source, library, options.link_flags)
    seconds = time.perf_counter() - start
    record = {"function": name, "sha256": file_digest(library), "compiler": compiler_identity(compiler),
              "flags": list(options.flags), "link_flags": list(options.link_flags), "casadi": ca.__version__,
              "compile_seconds": seconds, **extra}
    tmp_meta = meta.with_name(f".meta.{os.getpid()}.tmp")
    tmp_meta.write_text(json.dumps(record, indent=1))
    os.replace(tmp_meta, meta)
    loaded = _load(name, library, record["sha256"])
    if loaded is None:
        raise CodegenError(f"compiled {library} but casadi.external could not load {name!r} from it")
    return loaded, seconds


def compile_function(
    function: ca.Function, options: CodegenOptions = CodegenOptions()
) -> tuple[ca.Function, BuildInfo]:
    """Evaluate ``function`` as compiled C (or on the VM, per ``options.mode``).

    Returns the Function to call (a ``casadi.external`` in compiled mode, ``function`` itself in
    VM mode) and a :class:`BuildInfo`. With no compiler at ``options.compiler`` it falls back to
    the VM with one :class:`CodegenFallbackWarning` per process and compiler.

    Raises:
        CodegenError: CasADi cannot generate C for a part of the Function (e.g. the qpOASES or
            proxqp interfaces), the compiler exists but failed, or the cache directory is unusable.
    """
    name = function.name()
    if options.mode == "vm":
        return function, BuildInfo(name, "vm")
    compiler = resolve_compiler(options.compiler)
    if compiler is None:
        _warn_no_compiler(options)
        return function, BuildInfo(name, "vm")

    source_text = _generated_c(function)
    key = cache_key(source_text, compiler_identity(compiler), options.flags + ("--link",) + options.link_flags)
    folder = private_folder(options.cache_dir or default_cache_dir(), f"{name}-{key}")
    source, library, meta = folder / f"{name}.c", folder / f"{name}.so", folder / "meta.json"
    digest = _recorded_digest(meta)
    loaded = _load(name, library, digest)
    info = dict(name=name, mode="compiled", library=library, source=source,
                source_bytes=len(source_text.encode()), key=key)
    if loaded is not None:
        return loaded, BuildInfo(built=False, **info)

    loaded, seconds = _build(name, compiler, options, source, library, meta, source_text, {})
    return loaded, BuildInfo(built=True, compile_seconds=seconds, **info)
