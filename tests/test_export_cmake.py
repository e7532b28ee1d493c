"""The exported C planner in a CMake build: the library and example build with -Wall -Wextra
-Werror, install a package that ``find_package(tvdcm_planner)`` finds, work through
``add_subdirectory()``, and a C program linked against them plans what ``tvdcm plan`` plans."""

from __future__ import annotations

import os
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

from tvdcm_ocp.experiments.cli import main
from tvdcm_ocp.experiments.config_file import load_yaml
from tvdcm_ocp.experiments.export_c import read_plan_text
from tvdcm_ocp.experiments.planning import plan_from_config
from tvdcm_ocp.experiments.planning_config import footsteps_from_config, planner_params_from_config
from tvdcm_ocp.planning.planner import initial_com

ROOT = Path(__file__).resolve().parents[1]
CONFIG = ROOT / "configs" / "fig4_stairs_turn.yaml"  # the Fig. 4 plan: MPC from the standing state
STRICT = "-Wall -Wextra -Werror"
KEYS = ("t", "omega", "omega_dot", "alpha", "zmp", "ecmp", "vrp", "dcm", "dcm_dot", "com", "com_dot", "com_ddot",
        "force", "com_height_ref", "phase", "step_index")


def _cmake() -> str | None:
    """The cmake of the test extra (pip package ``cmake``), else one on PATH."""
    try:
        from cmake import CMAKE_BIN_DIR

        exe = Path(CMAKE_BIN_DIR) / "cmake"
        if exe.is_file():
            return str(exe)
    except ImportError:
        pass
    return shutil.which("cmake")


CMAKE = _cmake()
pytestmark = pytest.mark.skipif(CMAKE is None or shutil.which("gcc") is None, reason="needs cmake and gcc")


def _run(*cmd, cwd=None) -> str:
    env = {**os.environ, "CC": "gcc"}
    result = subprocess.run([str(c) for c in cmd], cwd=cwd, capture_output=True, text=True, env=env)
    output = result.stdout + result.stderr
    assert result.returncode == 0, f"{' '.join(map(str, cmd))}\n{output}"
    return output


def _configure_and_build(source: Path, build: Path, *options: str) -> str:
    out = _run(CMAKE, "-S", source, "-B", build, "-DCMAKE_BUILD_TYPE=Release", "-DCMAKE_C_COMPILER=gcc",
               f"-DCMAKE_C_FLAGS={STRICT}", *options)
    return out + _run(CMAKE, "--build", build)


def _relative_error(c_plan: dict, plan) -> float:
    worst = 0.0
    for key in KEYS:
        ref = np.asarray(plan.arrays()[key], dtype=float)
        worst = max(worst, float(np.max(np.abs(c_plan[key] - ref)) / max(1.0, np.max(np.abs(ref)))))
    return worst


def _consumer_source(config: Path) -> str:
    """A C program that fills a request in code (the config's footsteps, its standing initial
    state) and prints t and the DCM of every sample."""
    sec = load_yaml(config)
    footsteps = footsteps_from_config(sec.section("footsteps"))
    params = planner_params_from_config(sec.section("planner"))
    f = lambda v: repr(float(v))  # noqa: E731  (shortest digits that read back exactly)
    com0 = initial_com(footsteps, params.com_height)
    lines = []
    for name, pose in (("initial_left", footsteps.initial_left), ("initial_right", footsteps.initial_right)):
        lines += [f"req.{name}.{a} = {f(getattr(pose, a))};" for a in ("x", "y", "z", "yaw")]
    lines += [f"req.sole_heel = {f(footsteps.sole.heel)};", f"req.sole_toe = {f(footsteps.sole.toe)};",
              f"req.sole_width = {f(footsteps.sole.width)};",
              f"req.final_ds_duration = {f(footsteps.final_ds_duration)};",
              f"req.final_hold = {f(footsteps.final_hold)};", f"req.dt = {f(params.dt)};",
              f"req.com_height = {f(params.com_height)};", f"req.mass = {f(params.mass)};",
              f"req.zmp_ds_end = {f(params.zmp.ds_end)};", f"req.zmp_ss_end = {f(params.zmp.ss_end)};",
              f"req.constant_omega = {1 if params.omega_mode == 'constant' else 0};", "req.dcm0_from_plan = 0;"]
    for i in range(3):
        lines += [f"req.com0[{i}] = {f(com0[i])};", f"req.dcm0[{i}] = {f(com0[i])};", f"req.dcm_dot0[{i}] = 0.0;"]
    for k, s in enumerate(footsteps.steps):
        side = "TVDCM_LEFT" if s.side.name == "LEFT" else "TVDCM_RIGHT"
        lines += [f"req.steps[{k}].side = {side};", f"req.steps[{k}].ds_duration = {f(s.ds_duration)};",
                  f"req.steps[{k}].ss_duration = {f(s.ss_duration)};"]
        lines += [f"req.steps[{k}].pose.{a} = {f(getattr(s.pose, a))};" for a in ("x", "y", "z", "yaw")]
    body = "\n  ".join(lines)
    return f"""#include <stdio.h>
#include "tvdcm_planner.h"

static tvdcm_request req;
static tvdcm_plan_result plan;

int main(void) {{
  tvdcm_planner* planner;
  int status, k;
  tvdcm_request_defaults(&req);
  {body}
  planner = tvdcm_planner_create();
  if (!planner) return 3;
  status = tvdcm_planner_plan(planner, &req, &plan);
  tvdcm_planner_destroy(planner);
  if (status != TVDCM_OK) {{
    fprintf(stderr, "%s\\n", tvdcm_status_string(status));
    return 1;
  }}
  printf("# t dcm_0 dcm_1 dcm_2\\n");
  for (k = 0; k < (int)plan.n_samples[0]; ++k)
    printf("%.17g %.17g %.17g %.17g\\n", plan.t[k], plan.dcm[k][0], plan.dcm[k][1], plan.dcm[k][2]);
  return 0;
}}
"""


@pytest.fixture(scope="module")
def exported(tmp_path_factory):
    """`tvdcm export-c --config` for the Fig. 4 plan, built with CMake (-Werror) and installed."""
    root = tmp_path_factory.mktemp("cmake")
    source, build, prefix = root / "tvdcm_planner", root / "build", root / "prefix"
    assert main(["export-c", "--out", str(source), "--config", str(CONFIG)]) == 0
    log = _configure_and_build(source, build, "-DTVDCM_PLANNER_WERROR=ON", f"-DCMAKE_INSTALL_PREFIX={prefix}")
    log += _run(CMAKE, "--install", build)
    return {"root": root, "source": source, "build": build, "prefix": prefix, "log": log,
            "plan": plan_from_config(load_yaml(CONFIG))}


def _consumer_project(folder: Path, link_lines: str) -> Path:
    folder.mkdir()
    (folder / "consumer.c").write_text(_consumer_source(CONFIG))
    (folder / "CMakeLists.txt").write_text(f"""cmake_minimum_required(VERSION 3.14)
project(consumer LANGUAGES C)
set(CMAKE_C_STANDARD 99)
set(CMAKE_C_STANDARD_REQUIRED ON)
set(CMAKE_C_EXTENSIONS OFF)
{link_lines}
add_executable(consumer consumer.c)
target_link_libraries(consumer PRIVATE tvdcm_planner::tvdcm_planner)
""")
    return folder


def _check_consumer_plan(exe: Path, plan) -> None:
    result = subprocess.run([str(exe)], capture_output=True, text=True)
    assert result.returncode == 0, result.stderr
    data = np.loadtxt(result.stdout.splitlines(), ndmin=2)
    assert data.shape == (plan.n, 4)
    np.testing.assert_array_equal(data[:, 0], plan.t)
    assert np.max(np.abs(data[:, 1:] - plan.dcm)) <= 1e-10 * max(1.0, np.max(np.abs(plan.dcm)))


def test_cmake_builds_the_library_and_example_warning_free_and_installs_a_package(exported):
    assert "warning" not in exported["log"].lower()
    prefix = exported["prefix"]
    libs = list(prefix.glob("lib*/**/libtvdcm_planner.a"))
    assert len(libs) == 1
    headers = sorted(p.name for p in (prefix / "include" / "tvdcm_planner").iterdir())
    assert headers == ["tvdcm_config.h", "tvdcm_planner.h"]  # the kernel's header stays private
    configs = {p.name for p in prefix.glob("lib*/cmake/tvdcm_planner/*.cmake")}
    assert {"tvdcm_plannerConfig.cmake", "tvdcm_plannerConfigVersion.cmake", "tvdcm_plannerTargets.cmake"} <= configs
    assert (prefix / "bin" / "tvdcm_plan").is_file()


def test_export_c_config_request_starts_the_mpc_from_the_configs_standing_state(exported):
    """The request carries the config's initial DCM (``initial: {dcm: standing}``): the installed
    example plans exactly what ``tvdcm plan`` plans, from the standing CoM."""
    sec = load_yaml(CONFIG)
    footsteps = footsteps_from_config(sec.section("footsteps"))
    com0 = initial_com(footsteps, planner_params_from_config(sec.section("planner")).com_height)
    lines = dict(line.split(" ", 1) for line in (exported["source"] / "request.txt").read_text().splitlines()
                 if line and not line.startswith("#") and not line.startswith("step "))
    np.testing.assert_array_equal(np.array(lines["dcm0"].split(), float), com0)
    np.testing.assert_array_equal(np.array(lines["dcm_dot0"].split(), float), np.zeros(3))
    out = exported["root"] / "plan.txt"
    _run(exported["prefix"] / "bin" / "tvdcm_plan", exported["source"] / "request.txt", out)
    c_plan = read_plan_text(out)
    plan = exported["plan"]
    np.testing.assert_allclose(c_plan["dcm"][0], com0, rtol=0, atol=1e-15)
    assert _relative_error(c_plan, plan) <= 1e-10


def test_a_c_program_finds_the_installed_package_links_it_and_plans(exported):
    project = _consumer_project(exported["root"] / "find_package", "find_package(tvdcm_planner REQUIRED)")
    build = project / "build"
    log = _configure_and_build(project, build, f"-DCMAKE_PREFIX_PATH={exported['prefix']}")
    assert "warning" not in log.lower()
    _check_consumer_plan(build / "consumer", exported["plan"])


def test_a_c_program_builds_the_planner_through_add_subdirectory_and_plans(exported):
    project = _consumer_project(exported["root"] / "subdirectory",
                                f'add_subdirectory("{exported["source"]}" tvdcm_planner)')
    build = project / "build"
    log = _configure_and_build(project, build, "-DTVDCM_PLANNER_WERROR=ON")
    assert "warning" not in log.lower()
    assert not (build / "tvdcm_planner" / "tvdcm_plan").exists()  # no example inside another project
    _check_consumer_plan(build / "consumer", exported["plan"])
