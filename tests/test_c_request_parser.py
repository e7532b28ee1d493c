"""The exported planner's request-file parser (main.c) and the library's request checks, built with
AddressSanitizer and UndefinedBehaviorSanitizer: every malformed file is refused with its own
message and exit code, and the sanitizers find nothing."""

from __future__ import annotations

import os
import re
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

from tvdcm_ocp.experiments.export_c import export_for, read_plan_text
from tvdcm_ocp.planning import PlannerParams, plan_walk
from tvdcm_ocp.references import walk_footsteps

pytestmark = pytest.mark.skipif(shutil.which("gcc") is None, reason="needs gcc")
SANITIZE = ["-fsanitize=address,undefined", "-fno-sanitize-recover=all", "-fno-omit-frame-pointer"]
ENV = {**os.environ, "ASAN_OPTIONS": "abort_on_error=0:exitcode=99", "UBSAN_OPTIONS": "exitcode=99:print_stacktrace=1"}
PARAMS = PlannerParams(dt=0.01)


def _footsteps():
    return walk_footsteps(2, stride=0.2, ds_duration=0.3, ss_duration=0.7, final_ds_duration=0.3, final_hold=0.2)


@pytest.fixture(scope="module")
def planner(tmp_path_factory):
    """The exported planner (2 steps, no MPC) and its example built with the sanitizers."""
    out = tmp_path_factory.mktemp("sanitized")
    export_for(out, _footsteps(), PARAMS, None)
    build = subprocess.run(["gcc", "-std=c99", "-D_POSIX_C_SOURCE=199309L", "-O1", "-g", "-Wall", "-Wextra", "-Werror",
                            *SANITIZE, "main.c", "tvdcm_planner.c", "-lm", "-o", "tvdcm_plan_sanitized"],
                           cwd=out, capture_output=True, text=True)
    if build.returncode and "sanitize" in build.stderr and "cannot find" in build.stderr:
        pytest.skip("gcc without the sanitizer runtimes")
    assert build.returncode == 0, build.stderr
    return out


def _run(folder: Path, content: bytes | str) -> subprocess.CompletedProcess:
    path = folder / "case.txt"
    path.write_bytes(content.encode() if isinstance(content, str) else content)
    run = subprocess.run(["./tvdcm_plan_sanitized", "case.txt", "out.txt"], cwd=folder, capture_output=True, env=ENV)
    stderr = run.stderr.decode(errors="replace")
    assert run.returncode != 99 and "runtime error" not in stderr and "Sanitizer" not in stderr, stderr
    return subprocess.CompletedProcess(run.args, run.returncode, run.stdout, stderr)


def _valid(folder: Path) -> str:
    return (folder / "request.txt").read_text()


def _replace(text: str, key: str, line: str) -> str:
    out, n = re.subn(rf"^{key} .*$", line, text, flags=re.M)
    assert n == 1, key
    return out


def test_the_sanitized_planner_plans_the_valid_request_as_numpy_does(planner):
    run = _run(planner, _valid(planner))
    assert run.returncode == 0, run.stderr
    plan, truth = read_plan_text(planner / "out.txt"), plan_walk(_footsteps(), PARAMS)
    assert np.max(np.abs(plan["dcm"] - truth.dcm)) <= 1e-12 * np.max(np.abs(truth.dcm))


def _drop(text: str, key: str) -> str:
    return re.sub(rf"^{key} .*\n", "", text, flags=re.M)


# (case, edit of the valid request, exit code, what stderr says)
MALFORMED = [
    ("empty", lambda t: "", 2, "missing key 'initial_left'"),
    ("comments_only", lambda t: "# nothing\n\n   \n", 2, "missing key"),
    ("truncated_mid_line", lambda t: t[: t.index("mpc ") + 6], 2, "mpc: expects 4 values, got 1"),
    ("truncated_before_steps", lambda t: t[: t.index("step ")], 2, "0 step lines, this planner takes 2"),
    ("trailing_junk", lambda t: _replace(t, "dt", "dt 0.005abc"), 2, "dt: '0.005abc' is not a finite number"),
    ("extra_value", lambda t: _replace(t, "mass", "mass 90 7"), 2, "mass: expects 1 values, got more"),
    ("duplicate_key", lambda t: t + "dt 0.02\n", 2, "dt: given twice"),
    ("missing_key", lambda t: _drop(t, "com_height"), 2, "missing key 'com_height'"),
    ("flag_nan", lambda t: _replace(t, "constant_omega", "constant_omega nan"), 2, "constant_omega: must be 0 or 1"),
    ("flag_two", lambda t: _replace(t, "constant_omega", "constant_omega 2"), 2, "constant_omega: must be 0 or 1"),
    ("nan", lambda t: _replace(t, "com_height", "com_height nan"), 2, "com_height: 'nan' is not a finite number"),
    ("infinity", lambda t: _replace(t, "final_hold", "final_hold inf"), 2, "'inf' is not a finite number"),
    ("huge_overflowing", lambda t: _replace(t, "mass", "mass 1e999"), 2, "mass: '1e999' is not a finite number"),
    ("huge_dt", lambda t: _replace(t, "dt", "dt 1e308"), 2, "status -5"),
    ("denormal_dt", lambda t: _replace(t, "dt", "dt 1e-320"), 2, "status -5"),
    ("too_many_samples", lambda t: _replace(t, "dt", "dt 0.001"), 2, "status -5"),
    ("huge_com0", lambda t: _replace(t, "com0", "com0 1e308 -1e308 1e308"), 1, "status 2"),
    ("negative_duration", lambda t: t.replace(" 0.3 0.7\n", " -0.3 0.7\n", 1), 2, "status -3, packed index 18"),
    ("zero_mass", lambda t: _replace(t, "mass", "mass 0"), 2, "status -3"),
    ("binary_junk", lambda t: bytes(range(256)) * 3, 2, "is not text"),
    ("nul_byte", lambda t: t.replace("mass", "ma\0ss").encode(), 2, "byte 0x00 is not text"),
    ("long_line", lambda t: "dt " + "1" * 5000 + "\n", 2, "line too long"),
    ("unknown_key", lambda t: t + "gravity 9.81\n", 2, "unknown key 'gravity'"),
    ("too_many_footsteps", lambda t: t + "step left 0.6 0.1 0 0 0.3 0.7\n", 2, "more steps than"),
    ("bad_side", lambda t: t.replace("step left", "step up", 1), 2, "the side must be left or right"),
    ("dcm0_alone", lambda t: t + "dcm0 0 0 0.85\n", 2, "give both or neither"),
    ("moments_of_the_wrong_count", lambda t: t + "moment 1 2\n" * 5, 2, "status -7"),
    ("too_many_moments", lambda t: t + "moment 0 0\n" * 400, 2, "more lines than this planner's TVDCM_CAPACITY"),
]


@pytest.mark.parametrize("case, edit, code, message", MALFORMED, ids=[m[0] for m in MALFORMED])
def test_a_malformed_request_is_refused_with_its_code_and_the_sanitizers_find_nothing(planner, case, edit, code,
                                                                                      message):
    run = _run(planner, edit(_valid(planner)))
    assert run.returncode == code, (case, run.returncode, run.stderr)
    assert message in run.stderr, (case, run.stderr)


def test_moment_lines_shift_the_ecmp_as_the_python_planner_does(planner):
    from tvdcm_ocp.references.polynomials import PiecewisePolynomial

    footsteps = _footsteps()
    moments = PiecewisePolynomial(np.array([0.0, 1.0, 3.0]), np.array([[[4.0, -2.0], [1.0, 3.0]], [[-3.0, 1.0], [0.0, 0.0]]]))
    params = PlannerParams(dt=0.01, moments=moments)
    t = params.dt * np.arange(plan_walk(footsteps, params).n)
    lines = "".join(f"moment {float(a)!r} {float(b)!r}\n" for a, b in moments(t))
    run = _run(planner, _valid(planner) + lines)
    assert run.returncode == 0, run.stderr
    plan, truth = read_plan_text(planner / "out.txt"), plan_walk(footsteps, params)
    np.testing.assert_allclose(plan["ecmp"], truth.ecmp, rtol=0, atol=1e-14)
    assert np.max(np.abs(plan["dcm"] - truth.dcm)) <= 1e-12 * np.max(np.abs(truth.dcm))
