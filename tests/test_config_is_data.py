"""A config file is data: it never chooses the compiler, its flags or where libraries are loaded from;
the compiler comes from $TVDCM_CC (else $CC, else cc), the cache folder from --cache-dir or
$TVDCM_CACHE_DIR, and a library is loaded only from a private folder of this user."""

from __future__ import annotations

import os
import shutil
import stat
import subprocess
import sys
from pathlib import Path

import casadi as ca
import pytest
import yaml

from tvdcm_ocp.codegen import CodegenOptions, compile_function
from tvdcm_ocp.codegen.trust import UnsafeCacheError, check_cache_root
from tvdcm_ocp.experiments.cli import main

ROOT = Path(__file__).resolve().parents[1]
CC = shutil.which("cc") or shutil.which("gcc")
needs_cc = pytest.mark.skipif(CC is None, reason="needs a C compiler")
PLAN = {"name": "p", "kind": "plan", "figures": [],
        "footsteps": {"generator": {"type": "flat", "n_steps": 2, "stride": 0.2}},
        "planner": {"dt": 0.005, "backend": "compiled"}}


def _run(tmp_path, capsys, config: dict, *argv) -> tuple[int, str]:
    path = tmp_path / "c.yaml"
    path.write_text(yaml.safe_dump(config))
    cwd = os.getcwd()
    os.chdir(tmp_path)
    try:
        status = main([a.replace("{config}", str(path)) for a in argv])
    finally:
        os.chdir(cwd)
    return status, capsys.readouterr().err.strip()


def _scale(k: float) -> ca.Function:
    x = ca.SX.sym("x")
    return ca.Function("trust_scale", [x], [k * x])


@pytest.mark.parametrize("codegen, field", [
    ({"compiler": "/bin/sh", "flags": ["-c", "touch PWNED; exec cc \"$@\"", "sh"]}, "compiler"),
    ({"flags": ["-wrapper", "/bin/sh,-c,touch PWNED"]}, "flags"),
    ({"flags": ["-x", "c", "c.yaml", "-x", "none"]}, "flags"),
    ({"cache_dir": "/"}, "cache_dir"),
])
def test_a_config_naming_a_compiler_flags_or_cache_folder_is_refused_before_anything_runs(tmp_path, capsys,
                                                                                           codegen, field):
    config = {**PLAN, "planner": {**PLAN["planner"], "codegen": codegen}}
    status, err = _run(tmp_path, capsys, config, "plan", "{config}", "--out", "plan.npz")
    assert status == 2 and err.count("\n") == 0
    assert err.startswith(f"tvdcm: error: planner.codegen.{field}: ")
    assert ("TVDCM_CC" in err) if field != "cache_dir" else ("--cache-dir" in err)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["c.yaml"]  # no PWNED, no plan, no cache


def test_a_sweep_whose_base_names_a_compiler_is_refused_while_validating(tmp_path, capsys):
    base = {k: v for k, v in PLAN.items() if k != "name"}
    base["planner"] = {**base["planner"], "codegen": {"compiler": "/bin/sh"}}
    sweep = {"name": "s", "kind": "sweep", "base": base, "sweep": {"grid": {"planner.dt": [0.005, 0.01]}}}
    status, err = _run(tmp_path, capsys, sweep, "run", "{config}", "--results", "r", "--serial", "--quiet")
    assert status == 2 and "planner.codegen.compiler" in err and err.count("\n") == 0
    assert not (tmp_path / "r").exists()


@needs_cc
def test_the_compiler_is_the_one_tvdcm_cc_names(tmp_path, monkeypatch):
    log = tmp_path / "ran.txt"
    wrapper = tmp_path / "my-cc"
    wrapper.write_text(f"#!/bin/sh\necho \"$@\" >> {log}\nexec {CC} \"$@\"\n")
    wrapper.chmod(0o755)
    monkeypatch.setenv("TVDCM_CC", str(wrapper))
    monkeypatch.setenv("CC", "/nonexistent/cc")  # TVDCM_CC wins over CC
    compiled, info = compile_function(_scale(3.0), CodegenOptions(cache_dir=tmp_path / "cache"))
    assert info.built and float(compiled(2.0)) == 6.0
    assert "trust_scale.c" in log.read_text()
    assert str(wrapper) in (info.library.parent / "meta.json").read_text()  # and in the cache key


@needs_cc
def test_the_cache_folder_is_created_private_and_holds_the_library(tmp_path):
    root = tmp_path / "new" / "cache"
    _, info = compile_function(_scale(2.0), CodegenOptions(cache_dir=root))
    assert info.library.parent.parent == root
    for folder in (root, info.library.parent):
        assert stat.S_IMODE(folder.stat().st_mode) == 0o700
    assert stat.S_IMODE(info.library.stat().st_mode) & 0o022 == 0


@needs_cc
@pytest.mark.parametrize("damage", ["group-writable library", "world-writable cache", "linked library",
                                    "foreign library"])
def test_a_library_or_cache_someone_else_could_write_is_never_loaded(tmp_path, damage):
    root = tmp_path / "cache"
    options = CodegenOptions(cache_dir=root)
    _, info = compile_function(_scale(5.0), options)
    if damage == "group-writable library":
        info.library.chmod(0o775)
    elif damage == "world-writable cache":
        root.chmod(0o777)
    elif damage == "linked library":
        elsewhere = tmp_path / "elsewhere.so"
        shutil.copyfile(info.library, elsewhere)
        info.library.unlink()
        info.library.symlink_to(elsewhere)
    else:
        if os.geteuid() != 0:
            pytest.skip("changing a file's owner needs root")
        os.chown(info.library, 65534, 65534)
    with pytest.raises(UnsafeCacheError, match="cache folder") as raised:
        compile_function(_scale(5.0), options)
    assert "\n" not in str(raised.value) and "--cache-dir" in str(raised.value)


def test_a_cache_under_a_folder_others_may_write_is_refused_unless_sticky(tmp_path):
    shared = tmp_path / "shared"
    shared.mkdir()
    shared.chmod(0o777)
    with pytest.raises(UnsafeCacheError, match="writable by others"):
        check_cache_root(shared / "cache")
    shared.chmod(0o1777)  # like /tmp: nobody else can rename our entries
    assert check_cache_root(shared / "cache") == shared / "cache"


def test_cache_dir_option_refuses_a_folder_others_may_write_in_one_line(tmp_path, capsys):
    cache = tmp_path / "open"
    cache.mkdir()
    cache.chmod(0o777)
    status, err = _run(tmp_path, capsys, PLAN, "plan", "{config}", "--out", "plan.npz", "--cache-dir", str(cache))
    assert status == 2 and err.startswith("tvdcm: error: --cache-dir: ") and "writable by group or others" in err
    assert not (tmp_path / "plan.npz").exists() and not any(cache.iterdir())


@needs_cc
def test_cache_dir_option_is_where_a_compiled_plan_builds_its_libraries(tmp_path, capsys):
    cache = tmp_path / "kernels"
    config = {**PLAN, "planner": {**PLAN["planner"], "backend": "compiled"}}
    status, err = _run(tmp_path, capsys, config, "plan", "{config}", "--out", "plan.npz", "--cache-dir", str(cache))
    assert status == 0, err
    libraries = list(cache.glob("*/*.so"))
    assert libraries and all(stat.S_IMODE(p.parent.stat().st_mode) == 0o700 for p in libraries)
    assert os.environ.get("TVDCM_CACHE_DIR") != str(cache)  # the option does not leak out of the command


def test_validation_runs_no_compiler_at_all(tmp_path):
    """A config check in a process whose compiler would leave a trace: nothing is compiled."""
    log = tmp_path / "ran.txt"
    wrapper = tmp_path / "cc"
    wrapper.write_text(f"#!/bin/sh\necho ran >> {log}\nexit 1\n")
    wrapper.chmod(0o755)
    config = tmp_path / "c.yaml"
    config.write_text(yaml.safe_dump({**PLAN, "planner": {**PLAN["planner"], "dt": 0.3}}))
    env = {**os.environ, "TVDCM_CC": str(wrapper), "TVDCM_CACHE_DIR": str(tmp_path / "cache")}
    out = subprocess.run([sys.executable, "-m", "tvdcm_ocp.experiments.cli", "plan", str(config), "--out",
                          str(tmp_path / "p.npz")], capture_output=True, text=True, env=env, cwd=ROOT)
    assert out.returncode == 2 and "planner.dt" in out.stderr
    assert not log.exists() and not (tmp_path / "cache").exists()


@pytest.mark.parametrize("where, said", [("/", "system folder"), ("/usr/lib/tvdcm", "system folder /usr"),
                                         ("~", "home folder"), ("c.yaml", "is a file")])
def test_cache_dir_option_refuses_the_root_system_folders_home_and_files(tmp_path, capsys, where, said):
    status, err = _run(tmp_path, capsys, PLAN, "plan", "{config}", "--out", "plan.npz", "--cache-dir", where)
    assert status == 2 and err.startswith("tvdcm: error: --cache-dir: ") and said in err, err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["c.yaml"]


def test_the_filesystem_root_is_never_a_cache_folder():
    with pytest.raises(UnsafeCacheError, match="filesystem root"):
        check_cache_root("/")
