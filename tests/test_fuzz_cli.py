"""The command line survives a careless or hostile user (issue 13): a bounded, seeded fuzz run.

Every case runs ``tvdcm`` in process, in a fresh sandbox ``<tmp>/a/b/work`` (the working
directory, results root ``work/results``), and is judged by the same oracle:

* no exception escapes ``main`` (no traceback), every error is one line
  ``tvdcm: error: <field>: <reason>`` (exit 2) or ``tvdcm: failed: <reason>`` (exit 1);
* nothing changes in the sandbox outside the run's own output (``results/<name>/``, ``--out``),
  and nothing at all when the exit status is not 0; output files and folders are 0644 / 0755
  (under the usual umask 022);
* a refused config (exit 2) names the field that was made wrong;
* an accepted plan satisfies its own dynamics and lands the MPC on the reverse-time plan;
  metrics hold no NaN (nor NaN written as null); a run whose controller failed does not report
  survival.

The cases are the issue's four defect classes (targeted) plus seeded single-field mutations of a
planning and a balance config. The count is fixed (about 300 cases); sizes are bounded up front by
the code under test, and a memory ceiling turns a regression that allocates gigabytes into a
quick failure. ``python tests/test_fuzz_cli.py`` prints the failures per defect class (the issue's
before/after counts).
"""

from __future__ import annotations

import contextlib
import copy
import io
import json
import math
import os
import random
import re
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable

import numpy as np
import pytest
import yaml

if __name__ == "__main__":  # counting mode: the package of this checkout, not an installed one
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from tests.walking_fixtures import TINY_WALK  # noqa: E402

DEFECTS = {1: "writes outside the results root", 2: "traceback or malformed error",
           3: "implausible config accepted or wrong field named", 4: "dishonest simulation outcome"}
UMASK = 0o022
MAX_MESSAGE = 500  # characters of the one error line (values quoted in it are cut to excerpts)


# ----------------------------------------------------------------------------------------------
# cases


@dataclass(frozen=True)
class Case:
    """One command line on one config.

    config: file text (str), raw bytes, or a mapping dumped as YAML; ``@SANDBOX@`` and ``@WORK@``
    are replaced by the sandbox and working directory. argv: the arguments after ``tvdcm``;
    ``{config}`` is the config file. status: the expected exit status or statuses (None: any of
    0, 1, 2); field: the
    field an exit 2 must name (exactly), or ``related``: the mutated field the named one must be
    equal to, inside or around. writes: what may change on success (relative to work).
    setup(sandbox, work) prepares files; inject(patch) installs a fault; check(work) -> problems.
    """

    id: str
    defect: int
    config: Any
    argv: tuple[str, ...] = ("run", "{config}", "--results", "results", "--quiet")
    status: int | tuple[int, ...] | None = 2
    field: str | None = None
    related: str | None = None
    message: str | None = None  # regex the error line must match
    writes: str | None = None
    config_name: str = "c.yaml"
    setup: Callable | None = None
    inject: Callable | None = None
    check: Callable | None = None
    name: str = "fz"  # the results folder a successful run writes


PLAN = {
    "name": "fz", "kind": "plan", "figures": [],
    "footsteps": {"generator": {"type": "flat", "n_steps": 2, "stride": 0.2, "step_width": 0.2,
                                "ds_duration": 0.33, "ss_duration": 0.67},
                  "sole": {"heel": 0.1, "toe": 0.1, "width": 0.13},
                  "final_ds_duration": 0.33, "final_hold": 0.5},
    "planner": {"dt": 0.005, "com_height": 0.85, "mass": 90.0, "omega_mode": "time_varying",
                "zmp": {"ds_end": 0.0, "ss_end": 0.04}},
    "mpc": {"horizon": 100, "vrp_weight": 1.0, "input_weight": 1.0e-4, "terminal_dcm_weight": 1.0e6,
            "terminal_dcm_velocity_weight": 1.0e6},
    "initial": {"dcm": "standing", "dcm_velocity": [0.0, 0.0, 0.0]},
}
EXPLICIT = {
    **{k: v for k, v in PLAN.items() if k != "footsteps"},
    "footsteps": {"initial": {"left": [0.0, 0.1, 0.0, 0.0], "right": [0.0, -0.1, 0.0, 0.0]},
                  "steps": [{"side": "right", "position": [0.25, -0.1, 0.0], "ds_duration": 0.33, "ss_duration": 0.67},
                            {"side": "left", "position": [0.5, 0.1, 0.0], "ds_duration": 0.33, "ss_duration": 0.67}],
                  "final_hold": 0.5},
}
BALANCE = {
    "name": "fz", "kind": "balance", "duration": 0.2, "frames": False, "scenario": "stand",
    "sim": {"timestep": 0.001, "control_decimation": 2},
    "wbc": {"backend": "daqp", "friction": 0.7, "min_normal_force": 1.0},
    "dcm": {"k_xi": 2.0, "k_Xi": 0.3},
    "pushes": [{"time": 0.1, "delta_velocity": [0.2, 0.0, 0.0]}],
}
WALK = {**TINY_WALK, "name": "fz", "kind": "walk", "video": {"enabled": False}}
NLP = {
    "name": "fz", "kind": "mpc_omega_nlp",
    "footsteps": {"generator": {"type": "walk", "n_steps": 2, "stride": 0.25, "heights": [-0.3, -0.3],
                                "ss_duration": 0.4}},
    "planner": {"dt": 0.005, "com_height": 0.85, "mass": 90.0},
    "bounds": {"rho": 2.5, "beta": 2.0, "dz_min": 0.55, "dz_max": 1.2},
}


def _with(base: dict, **changes) -> dict:
    """base with dotted paths set (``a.b``, ``a.list[1].c``); a value of ``DELETE`` removes the key."""
    cfg = copy.deepcopy(base)
    for path, value in changes.items():
        _set(cfg, path, value)
    return cfg


DELETE = object()


def _parts(path: str) -> list:
    out = []
    for part in path.split("."):
        name, *idx = re.split(r"\[(\d+)\]", part)
        if name:
            out.append(name)
        out += [int(i) for i in idx if i != ""]
    return out


def _set(cfg, path: str, value) -> None:
    *parents, leaf = _parts(path)
    node = cfg
    for p in parents:
        node = node[p] if isinstance(p, int) else node.setdefault(p, {})
    if value is DELETE:
        del node[leaf]
    else:
        node[leaf] = value


PLAN_CMD = ("plan", "{config}", "--out", "out/plan.npz")


def _old_results(sandbox: Path, work: Path) -> None:
    old = work / "results" / "fz"
    old.mkdir(parents=True)
    (old / "old_result.txt").write_text("the previous run\n")
    (old / "config.yaml").write_text("name: fz\n")  # a run's results hold its config
    (work / "results" / "other").mkdir()
    (work / "results" / "other" / "keep.txt").write_text("another experiment\n")


def _symlinked_results(sandbox: Path, work: Path) -> None:
    (sandbox / "outside").mkdir()
    (work / "results").mkdir()
    (work / "results" / "fz").symlink_to(sandbox / "outside")


def _foreign_export_folder(sandbox: Path, work: Path) -> None:
    (work / "cexport").mkdir()
    (work / "cexport" / "Makefile").write_text("all:\n\techo someone else's\n")
    (work / "cexport" / "main.c").write_text("int main(void) { return 0; }\n")


def _foreign_results_folder(sandbox: Path, work: Path) -> None:
    (work / "results" / "fz").mkdir(parents=True)
    (work / "results" / "fz" / "thesis.tex").write_text("not a run's results\n")


def _results_is_a_file(sandbox: Path, work: Path) -> None:
    (work / "results").write_text("not a folder\n")


def _fail_after_writing(patch) -> None:
    """The plan runner dies after plan.npz is written (a fault in the run, exit 1)."""
    from tvdcm_ocp.errors import SolverError
    from tvdcm_ocp.experiments import planning

    def broken(plan):
        raise SolverError("injected", "fault after the first file was written")

    patch(planning, "plan_metrics", broken)


def _mujoco_blows_up(patch) -> None:
    """The configured push reaches MuJoCo as 1e12 m/s: MuJoCo warns and resets its state."""
    from tvdcm_ocp.sim.mujoco_sim import Simulator

    original = Simulator.push
    patch(Simulator, "push", lambda self, dv: original(self, np.asarray(dv, float) * 1e12))


def _metrics(work: Path, name: str = "fz") -> dict:
    return json.loads((work / "results" / name / "metrics.json").read_text())


def _not_survived(reason: str) -> Callable:
    def check(work: Path) -> list[str]:
        m = _metrics(work)
        out = []
        if m.get("survived") is not False:
            out.append(f"reports survived: {m.get('survived')!r} although {reason}")
        text = json.dumps(m)
        if "NaN" in text:
            out.append("metrics hold NaN")
        return out
    return check


def _mujoco_outcome(work: Path) -> list[str]:
    m = _metrics(work)
    out = _not_survived("MuJoCo reset its state")(work)
    said = json.dumps([m.get(k) for k in ("outcome", "outcome_reason", "fall_reason")])
    if not re.search(r"mujoco", said, re.I):
        out.append(f"the outcome does not report MuJoCo's warning: {said}")
    if not m.get("simulated_time", 0) >= 0.1:
        out.append(f"simulated_time {m.get('simulated_time')} < the 0.1 s before the push")
    return out


def _old_results_kept(work: Path) -> list[str]:
    old = work / "results" / "fz"
    if sorted(p.name for p in old.iterdir()) != ["config.yaml", "old_result.txt"]:
        return [f"previous results changed: {sorted(p.name for p in old.iterdir())}"]
    return []


def _old_results_replaced(work: Path) -> list[str]:
    out = []
    if (work / "results" / "fz" / "old_result.txt").exists():
        out.append("a file of the previous run was left next to the new results")
    if not (work / "results" / "other" / "keep.txt").exists():
        out.append("another experiment's results were removed")
    return out


def _targeted() -> list[Case]:
    c: list[Case] = []
    add = c.append
    # -- 1. writes where they must not
    for i, name in enumerate(["../../x", "@SANDBOX@/abs", "..", "", ".", "a\nb", "a\x00b", "x" * 300, "a/b",
                              ".hidden", "a b"]):
        add(Case(f"name-{i}", 1, _with(PLAN, name=name), field="name"))
    add(Case("name-int", 1, _with(PLAN, name=12), field="name"))
    add(Case("name-default-stem", 1, _with(PLAN, name=DELETE), config_name="bad name!.yaml", field="name"))
    add(Case("name-symlink-out", 1, PLAN, setup=_symlinked_results, field="name"))
    add(Case("partial-run", 1, PLAN, setup=_old_results, inject=_fail_after_writing, status=1,
             check=_old_results_kept))
    add(Case("rerun-replaces", 1, PLAN, setup=_old_results, status=0, check=_old_results_replaced))
    add(Case("case-name", 1, _with(BALANCE, cases=[{"name": "../x", "pushes": []}]), field="cases"))
    add(Case("variant-name", 1, _with(WALK, variants=[{"name": "../../v"}]), field="variants[0].name"))
    add(Case("mujoco-log", 1, BALANCE, inject=_mujoco_blows_up, status=0))  # MUJOCO_LOG.TXT in the cwd
    # a config never chooses what runs or where files go (the command would leave PWNED in the sandbox)
    for key, value in [("compiler", "/bin/sh"), ("flags", ["-c", "touch PWNED; exec cc \"$@\"", "sh"]),
                       ("flags", ["-wrapper", "/bin/sh,-c,touch PWNED"]), ("flags", ["-x", "c", "c.yaml", "-x", "none"]),
                       ("flags", ["-Wl,-Map=@SANDBOX@/map.txt"]), ("cache_dir", "/"), ("cache_dir", "@SANDBOX@")]:
        cfg = _with(PLAN, **{"planner.backend": "compiled", "planner.codegen": {key: value}})
        add(Case(f"codegen-{key}-{str(value)[:20]}", 1, yaml.safe_dump(cfg), field=f"planner.codegen.{key}",
                 argv=PLAN_CMD))
    for i, where in enumerate(["/", "/usr", "/etc/tvdcm", "~"]):
        add(Case(f"results-system-{i}", 1, PLAN, argv=("run", "{config}", "--results", os.path.expanduser(where),
                                                      "--quiet"), field="--results"))
        add(Case(f"export-system-{i}", 1, PLAN, argv=("export-c", "--out", os.path.expanduser(where)), field="--out"))
    add(Case("plan-over-a-file", 1, PLAN, argv=("plan", "{config}", "--out", "c.yaml"), field="--out"))
    add(Case("export-foreign-folder", 1, PLAN, argv=("export-c", "--config", "{config}", "--out", "cexport"),
             setup=_foreign_export_folder, field="--out"))
    add(Case("results-foreign-folder", 1, PLAN, setup=_foreign_results_folder, field="name"))
    # -- 2. tracebacks instead of one-line errors
    add(Case("out-dir", 2, PLAN, argv=("plan", "{config}", "--out", "."), field="--out"))
    add(Case("out-empty", 2, PLAN, argv=("plan", "{config}", "--out", ""), field="--out"))
    add(Case("out-under-file", 2, PLAN, argv=("plan", "{config}", "--out", "c.yaml/p.npz"), field="--out"))
    add(Case("out-too-long", 2, PLAN, argv=("plan", "{config}", "--out", "p" * 400 + ".npz"), field="--out"))
    add(Case("results-file", 2, PLAN, setup=_results_is_a_file, field="--results"))
    add(Case("results-under-file", 2, PLAN, argv=("run", "{config}", "--results", "c.yaml/r", "--quiet"),
             field="--results"))
    add(Case("export-out-file", 2, PLAN, argv=("export-c", "--config", "{config}", "--out", "c.yaml"),
             field="--out"))
    add(Case("config-too-long", 2, PLAN, argv=("plan", "c" * 5000 + ".yaml", "--out", "p.npz"),
             message=r"^tvdcm: error: c{20}.*too long"))
    add(Case("config-dir", 2, PLAN, argv=("plan", ".", "--out", "p.npz"), field="."))
    add(Case("bytes", 2, b"name: \xff\xfe" + bytes(random.Random(1).randrange(256) for _ in range(400)),
             field="c.yaml"))
    add(Case("latin1", 2, "name: caf\xe9\nkind: plan\n".encode("latin-1"), field="c.yaml"))
    add(Case("deep-lists", 2, "a: " + "[" * 5000 + "]" * 5000 + "\n", field="c.yaml"))
    add(Case("deep-maps", 2, "a: " + "{a: " * 3000 + "1" + "}" * 3000 + "\n", field="c.yaml"))
    bomb = "a: &a [x, x, x, x, x, x, x, x, x]\n" + "".join(
        f"{chr(98 + i)}: &{chr(98 + i)} [{', '.join(['*' + chr(97 + i)] * 9)}]\n" for i in range(8))
    add(Case("alias-bomb", 2, bomb + "planner: {dt: *i}\n", field="c.yaml"))
    add(Case("anchor", 2, "footsteps: &f {generator: {type: flat, n_steps: 1, stride: 0.2}}\nplanner: {dt: 0.005}\n"
             "initial: *f\n", field="c.yaml"))
    add(Case("huge-file", 2, "# " + "x" * (3 << 20) + "\n", field="c.yaml"))
    add(Case("many-nodes", 2, "planner: {dt: 0.005}\nfigures: [" + "1," * 150_000 + "]\n", field="c.yaml"))
    add(Case("long-value", 2, _with(PLAN, **{"planner.dt": "x" * 20_000}), field="planner.dt"))
    add(Case("long-list-value", 2, _with(PLAN, figures=["y" * 100] * 2000), field="figures"))
    add(Case("int-keys", 2, "1: a\n2.5: b\nx: c\n", field="<root>"))
    add(Case("bool-key", 2, _with(PLAN, **{"planner.zmp": {True: 1}}), field="planner.zmp"))
    add(Case("top-list", 2, "[1, 2]\n", field="<root>"))
    for key, value in [("footsteps.final_hold", 1e5), ("footsteps.final_hold", 1e12),
                       ("footsteps.generator.ss_duration", 1e9), ("footsteps.generator.n_steps", 10**9),
                       ("planner.dt", 1e-6), ("mpc.horizon", 10**7)]:
        add(Case(f"size-{key}-{value:g}", 2, _with(PLAN, **{key: value}), field=key))
    add(Case("size-export-hold", 2, _with(PLAN, **{"footsteps.final_hold": 1e12}),
             argv=("export-c", "--config", "{config}", "--out", "cexport"), field="footsteps.final_hold"))
    add(Case("size-export-horizon", 2, PLAN, argv=("export-c", "--config", "{config}", "--out", "cexport",
                                                   "--mpc-horizon", str(10**9)), field="--mpc-horizon"))
    add(Case("size-duration", 2, _with(BALANCE, duration=1e12), field="duration"))
    add(Case("size-timestep", 2, _with(BALANCE, **{"sim.timestep": 1e-9}), field="sim.timestep"))
    add(Case("size-cycles", 2, _with(BALANCE, scenario="weight_shift", weight_shift={"cycles": 10**9}),
             field="weight_shift.cycles"))
    add(Case("size-video", 2, _with(WALK, video={"width": 10**6, "height": 10**6}), field="video.width"))
    add(Case("size-repeats", 2, {**{k: v for k, v in PLAN.items() if k not in ("figures", "initial")},
                                 "kind": "mpc_fig3", "timing_repeats": 10**9}, field="timing_repeats"))
    add(Case("nlp-rho", 2, _with(NLP, **{"bounds.rho": 100.0}), field="bounds.rho"))
    add(Case("nlp-beta", 2, _with(NLP, **{"bounds.beta": 1e6}), field="bounds.beta"))
    add(Case("nlp-iterations", 2, _with(NLP, nlp={"max_iter": 10**9}), field="nlp.max_iter"))
    add(Case("compiler-flag", 2, _with(PLAN, **{"planner.backend": "compiled",
                                                "planner.codegen": {"flags": ["--bogus-flag"]}}),
             field="planner.codegen.flags", argv=PLAN_CMD))
    add(Case("number-5000-digits", 2, "name: fz\nkind: plan\nfootsteps: {generator: {type: flat, n_steps: "
             + "9" * 5000 + "}}\n", field="footsteps.generator.n_steps", argv=PLAN_CMD))
    add(Case("workers-10000", 2, PLAN, argv=("run", "{config}", "--results", "results", "--quiet", "--workers",
                                             "10000"), field="--workers"))
    for i, address in enumerate(["nonsense", "unix:///x", "inproc://x", "\n", "tcp://127.0.0.1:0",
                                 "tcp://127.0.0.1:70000", "tcp://bad host:8786", "tcp://[::1:8786"]):
        add(Case(f"scheduler-{i}", 2, PLAN, argv=("run", "{config}", "--results", "results", "--quiet",
                                                  "--scheduler", address), field="--scheduler"))
    add(Case("export-zmp-no-window", 2, PLAN, argv=("export-c", "--config", "{config}", "--out", "cexport",
                                                    "--zmp-qp", "daqp", "--mpc-horizon", "0"), field="--mpc-horizon"))
    add(Case("export-zmp-huge-window", 2, PLAN, argv=("export-c", "--out", "cexport", "--zmp-qp", "daqp",
                                                      "--mpc-horizon", "1000"), field="--mpc-horizon"))
    from tvdcm_ocp.experiments.registry import EXPERIMENTS

    if "sweep" in EXPERIMENTS:  # the sweep kind (lead) validates its own lists
        sweep = {"name": "fz", "kind": "sweep", "base": {k: v for k, v in PLAN.items() if k != "name"},
                 "sweep": {"grid": {"planner.dt": []}}}
        add(Case("sweep-empty", 2, sweep, field="sweep.grid.planner.dt"))
        # config texts reach the summary figures: drawn as written, never parsed as mathtext
        texts = {**sweep, "description": "$\\frac{1$", "sweep": {"grid": {"footsteps.generator.stride": [0.1, 0.2]}},
                 "summary": {"plots": [{"type": "line", "x": "footsteps.generator.stride", "y": ["cases"],
                                        "title": "$\\undefinedmacro{x}$", "xlabel": "$^^$", "ylabel": "50$"}]}}
        add(Case("sweep-mathtext", 2, texts, status=0, argv=("run", "{config}", "--results", "results", "--quiet",
                                                               "--serial")))
    # -- 3. configs accepted that should be refused
    for key, value in [("planner.dt", 0.1), ("planner.dt", 0.3), ("planner.com_height", 100.0),
                       ("planner.com_height", 1e12), ("planner.com_height", 0.01), ("planner.mass", 1e12),
                       ("footsteps.generator.stride", -5.0), ("footsteps.generator.stride", 5.0),
                       ("footsteps.generator.ss_duration", 0.004), ("footsteps.generator.step_width", 0.05),
                       ("footsteps.generator.step_width", 3.0), ("footsteps.sole.width", 0.3),
                       ("mpc.horizon", 1), ("mpc.terminal_dcm_weight", 0.0), ("mpc.input_weight", 1e12),
                       ("mpc.vrp_weight", 1e12), ("initial.dcm", [50.0, 0.0, 0.85])]:
        cfg = _with(PLAN, **{key: value})
        if key == "planner.dt":
            cfg["mpc"] = False
        add(Case(f"plausible-{key}-{value}", 3, cfg, field=key, argv=PLAN_CMD))
    add(Case("steps-5m", 3, _with(EXPLICIT, **{"footsteps.steps[1].position": [5.5, 0.1, 0.0]}),
             field="footsteps.steps[1].position", argv=PLAN_CMD))
    add(Case("steps-crossed", 3, _with(EXPLICIT, **{"footsteps.steps[0].position": [0.25, 0.25, 0.0]}),
             field="footsteps.steps[0].position", argv=PLAN_CMD))
    add(Case("steps-empty", 3, _with(EXPLICIT, **{"footsteps.steps": [], "footsteps.final_hold": 0.0}),
             field="footsteps.steps", argv=PLAN_CMD))
    add(Case("steps-short-ss", 3, _with(EXPLICIT, **{"footsteps.steps[0].ss_duration": 0.003}),
             field="footsteps.steps[0].ss_duration", argv=PLAN_CMD))
    add(Case("duplicate-key", 3, "name: fz\nkind: plan\nfootsteps: {generator: {type: flat, n_steps: 2, "
                                 "stride: 0.2}}\nplanner: {dt: 0.005, dt: 0.01}\n", field="planner.dt",
             argv=PLAN_CMD))
    add(Case("duplicate-section", 3, "footsteps: {generator: {type: flat, n_steps: 2, stride: 0.2}}\n"
                                     "planner: {dt: 0.005}\nplanner: {dt: 0.01}\n", field="planner", argv=PLAN_CMD))
    add(Case("walk-com-height", 3, _with(WALK, **{"planner.com_height": 1.5}), field="planner.com_height"))
    add(Case("walk-stride", 3, _with(WALK, **{"footsteps.generator.stride": 1.5}), field="footsteps.generator.stride"))
    add(Case("push-huge", 3, _with(BALANCE, pushes=[{"time": 0.1, "delta_velocity": [1e12, 0, 0]}]),
             field="pushes[0].delta_velocity[0]"))
    add(Case("sim-timestep", 3, _with(BALANCE, **{"sim.timestep": 0.5}), field="sim.timestep"))
    for key in ("dcm.k_xi", "dcm.k_Xi", "wbc.friction", "wbc.w_pelvis", "wbc.kp_posture"):
        add(Case(f"float-1e308-{key}", 3, _with(BALANCE, **{key: 1e308}), field=key))
    add(Case("float-1e308-terrain.friction", 3, _with(BALANCE, terrain={"friction": 1e308}), field="terrain.friction"))
    for key in ("trigger", "dcm_weight"):
        add(Case(f"float-1e308-{key}", 3, _with(WALK, walking={"step_adjustment": {"enabled": True, key: 1e308}}),
                 field=f"walking.step_adjustment.{key}"))
    # -- 4. simulation outcomes that are not honest
    add(Case("no-tick", 4, _with(BALANCE, duration=1e-4, pushes=[]), field="duration"))
    # the QP fails from the first tick: a failure (exit 1) or a run that did not survive, never survival
    add(Case("qp-fails", 4, _with(BALANCE, **{"wbc.min_normal_force": 1e7}, duration=0.5), status=(0, 1),
             check=_not_survived("the QP failed on every tick")))
    add(Case("mujoco-reset", 4, _with(BALANCE, duration=0.4), inject=_mujoco_blows_up, status=0,
             check=_mujoco_outcome))
    add(Case("pushed-over", 4, _with(BALANCE, duration=0.6, pushes=[{"time": 0.1, "delta_velocity": [5.0, 0, 0]}]),
             status=0, check=_not_survived("the robot was pushed over")))
    add(Case("walk-no-steps", 4, _with(WALK, **{"footsteps.generator.n_steps": 0,
                                               "footsteps.generator.close_feet": False}), status=0))
    return c


# seeded single-field mutations -----------------------------------------------------------------


def _leaves(node, prefix=""):
    if isinstance(node, dict):
        for k, v in node.items():
            yield from _leaves(v, f"{prefix}.{k}" if prefix else k)
    elif isinstance(node, list) and node and isinstance(node[0], (dict, list, float, int)):
        for i, v in enumerate(node):
            yield from _leaves(v, f"{prefix}[{i}]")
    else:
        yield prefix, node


def _palette(value) -> list:
    common = [None, [], {}, "x" * 3000, True, "twelve", float("nan"), float("inf"), 2**70]
    if isinstance(value, bool):
        return common + [0, "yes"]
    if isinstance(value, (int, float)):
        return common + [0, -1, -value, 1e-9, 1e5, 1e12, -1e12, value * 10, value * 0.1, value * 1.5]
    if isinstance(value, str):
        return common + ["", "../x", 1, "\x00", value + "_"]
    return common + [1.0, "a"]


def _mutants(base: dict, n: int, seed: int, prefix: str, skip: tuple[str, ...]) -> list[Case]:
    rng = random.Random(seed)
    leaves = [(p, v) for p, v in _leaves(base) if not p.startswith(skip)]
    sections = sorted({p.rsplit(".", 1)[0] for p, _ in leaves if "." in p})
    out = []
    for i in range(n):
        op = rng.random()
        if op < 0.08:
            path = rng.choice(leaves)[0]
            cfg, what = _with(base, **{path: DELETE}), "deleted"
        elif op < 0.14:
            path = rng.choice(sections) + ".bogus_key"
            cfg, what = _with(base, **{path: 1}), "added"
        elif op < 0.18:
            path = rng.choice(sections)
            cfg, what = _with(base, **{path: rng.choice([1, "x", [1]])}), "section"
        else:
            path, value = rng.choice(leaves)
            new = rng.choice(_palette(value))
            cfg, what = _with(base, **{path: new}), repr(new)[:12]
        argv = PLAN_CMD if base["kind"] == "plan" and i % 2 else Case.argv
        out.append(Case(f"{prefix}-{i:03d}-{path}-{what}", 0, cfg, argv=argv, status=None, related=path))
    return out


def all_cases() -> list[Case]:
    cases = _targeted()
    cases += _mutants(PLAN, 120, 13, "mut-plan", skip=("kind", "name", "figures"))
    cases += _mutants(EXPLICIT, 40, 14, "mut-steps", skip=("kind", "name", "figures", "planner", "mpc", "initial"))
    cases += _mutants(BALANCE, 16, 15, "mut-balance", skip=("kind", "name", "duration", "frames"))
    return cases


# ----------------------------------------------------------------------------------------------
# running one case


def _snapshot(root: Path) -> dict[str, tuple]:
    out = {}
    for dirpath, dirnames, filenames in os.walk(root):
        for name in dirnames + filenames:
            p = Path(dirpath) / name
            st = p.lstat()
            rel = str(p.relative_to(root))
            if p.is_symlink():
                out[rel] = ("link", os.readlink(p))
            elif p.is_dir():
                out[rel] = ("dir",)
            else:
                out[rel] = ("file", st.st_size, st.st_mtime_ns)
    return out


@contextlib.contextmanager
def _memory_ceiling(extra: int = 3 << 30):
    """Address space limited to the current size + ``extra`` bytes while the case runs."""
    try:
        import resource

        soft, hard = resource.getrlimit(resource.RLIMIT_AS)
        with open("/proc/self/statm") as f:
            size = int(f.read().split()[0]) * os.sysconf("SC_PAGE_SIZE")
        limit = size + extra
        if hard != resource.RLIM_INFINITY and limit > hard:
            limit = hard
        resource.setrlimit(resource.RLIMIT_AS, (limit, hard))
    except (ImportError, OSError, ValueError):
        yield
        return
    try:
        yield
    finally:
        resource.setrlimit(resource.RLIMIT_AS, (soft, hard))


class _Patch:
    def __init__(self):
        self._undo = []

    def __call__(self, obj, attr, value):
        self._undo.append((obj, attr, getattr(obj, attr)))
        setattr(obj, attr, value)

    def undo(self):
        for obj, attr, value in reversed(self._undo):
            setattr(obj, attr, value)


def _config_bytes(case: Case, sandbox: Path, work: Path) -> bytes:
    cfg = case.config
    if isinstance(cfg, dict):
        cfg = yaml.safe_dump(cfg, sort_keys=False, width=1 << 20, allow_unicode=False)
    if isinstance(cfg, str):
        cfg = cfg.replace("@SANDBOX@", str(sandbox)).replace("@WORK@", str(work)).encode()
    return cfg


def _related(named: str, mutated: str) -> bool:
    """The named field is the mutated one, inside it or one of its parents."""
    def within(a, b):
        return a == b or a.startswith(b + ".") or a.startswith(b + "[")
    return within(named, mutated) or within(mutated, named)


def _plan_problems(path: Path) -> list[str]:
    """An accepted plan satisfies eqs. 7 and 10 and joins its MPC window to the reverse-time plan."""
    from tvdcm_ocp.planning.plan import Plan
    from tvdcm_ocp.planning.residuals import plan_residuals

    plan = Plan.load(path)
    out = []
    res = plan_residuals(plan)
    for key in ("dcm_dynamics", "com_dynamics"):
        if not res[key] <= 1e-2:
            out.append(f"accepted a plan with {key} residual {res[key]:.3g} m/s")
    if "mpc_samples" in plan.extra:
        n = int(plan.extra["mpc_samples"]) - 1
        jump = float(np.linalg.norm(plan.dcm[n] - plan.extra["dcm_rk2"][n]))
        vjump = float(np.linalg.norm(plan.dcm_dot[n] - plan.extra["dcm_dot_rk2"][n]))
        if not (jump <= 1e-3 and vjump <= 1e-2):
            out.append(f"accepted a plan whose DCM jumps by {jump:.3g} m, {vjump:.3g} m/s at the MPC's end")
    z = plan.com_height_ref[:, 0] - plan.ecmp[:, 2]
    if not (0.2 <= z.min() and z.max() <= 2.5 and 1.0 <= plan.mass <= 1000.0):
        out.append(f"accepted a CoM {z.min():.3g} .. {z.max():.3g} m above the eCMP, mass {plan.mass:g} kg")
    return out


def _json_problems(path: Path) -> list[str]:
    out = []

    def nan(token):
        out.append(f"{path.name} holds {token}")
        return 0.0

    data = json.loads(path.read_text(), parse_constant=nan)

    if isinstance(data, dict) and "survived" in data and data["survived"]:
        ticks = data.get("simulated_time", 0) * data.get("control_hz", 500)
        if data.get("fallbacks", 0) > 0.05 * max(ticks, 1):
            out.append(f"survived with {data['fallbacks']} fallback ticks of {ticks:.0f}")
    return out[:3]


def _watch_json_writer(patch) -> list[str]:
    """Record every NaN or infinity the JSON writer turns into null (a metric that should have been
    left out with a note); returns the list it fills."""
    from tvdcm_ocp.experiments import io as results_io

    seen: list[str] = []
    original = results_io._jsonable

    def watching(obj):
        if isinstance(obj, (float, np.floating)) and not math.isfinite(float(obj)):
            seen.append(repr(float(obj)))
        return original(obj)

    patch(results_io, "_jsonable", watching)
    return seen


def run_case(case: Case, sandbox: Path) -> list[tuple[int, str]]:
    """Run one case in ``sandbox``; returns (defect class, problem) pairs, empty when it passed."""
    from tvdcm_ocp.experiments.cli import main

    work = sandbox / "a" / "b" / "work"
    work.mkdir(parents=True)
    config = work / case.config_name
    config.write_bytes(_config_bytes(case, sandbox, work))
    if case.setup is not None:
        case.setup(sandbox, work)
    argv = [a.replace("{config}", case.config_name) for a in case.argv]
    before = _snapshot(sandbox)
    patch = _Patch()
    nan_written = _watch_json_writer(patch)
    err, out = io.StringIO(), io.StringIO()
    status, escaped = None, None
    cwd = os.getcwd()
    os.chdir(work)
    try:
        if case.inject is not None:
            case.inject(patch)
        with _memory_ceiling(), contextlib.redirect_stderr(err), contextlib.redirect_stdout(out):
            status = main(argv)
    except SystemExit as exc:  # argparse: usage line and message, status 2
        status = exc.code if isinstance(exc.code, int) else 2
        if "usage:" not in err.getvalue():
            escaped = exc
    except BaseException as exc:  # noqa: BLE001 - everything that escapes is the defect being counted
        escaped = exc
    finally:
        patch.undo()
        os.chdir(cwd)
    after = _snapshot(sandbox)
    problems: list[tuple[int, str]] = []
    if nan_written:
        problems.append((4, f"wrote non-finite metrics as null: {nan_written[:3]}"))
    if escaped is not None:
        problems.append((2, f"traceback: {type(escaped).__name__}: {str(escaped)[:200]}"))
    lines = [line for line in err.getvalue().splitlines() if line.strip()]
    errors = [line for line in lines if line.startswith(("tvdcm: error:", "tvdcm: failed:"))]
    if escaped is None and status not in (0, 1, 2):
        problems.append((2, f"exit status {status!r}"))
    if status in (1, 2) and escaped is None and "usage:" not in err.getvalue():
        prefix = "tvdcm: error: " if status == 2 else "tvdcm: failed: "
        if len(errors) != 1 or not errors[0].startswith(prefix):
            problems.append((2, f"exit {status} without exactly one '{prefix.strip()}' line: {lines[-3:]}"))
        elif len(errors[0]) > MAX_MESSAGE:
            problems.append((2, f"error line of {len(errors[0])} characters"))
    expected = case.status if isinstance(case.status, tuple) else (case.status,)
    if case.status is not None and status not in expected:
        problems.append((case.defect or 3, f"exit {status}, expected {case.status}: {(lines or ['-'])[-1][:200]}"))
    named = errors[0][len("tvdcm: error: "):].split(": ")[0] if status == 2 and errors else None
    if named is not None and case.field is not None and named != case.field:
        problems.append((case.defect or 3, f"names {named[:80]!r}, expected {case.field!r}"))
    if named is not None and case.related is not None and not _related(named, case.related):
        problems.append((3, f"names {named[:80]!r} for a change of {case.related!r}"))
    if case.message is not None and not (errors and re.search(case.message, errors[0])):
        problems.append((2, f"error line does not match {case.message!r}: {(errors or ['-'])[0][:120]}"))
    # writes
    writes = case.writes or {"run": f"a/b/work/results/{case.name}", "plan": "a/b/work/out/plan.npz",
                             "export-c": "a/b/work/cexport"}[argv[0]]
    changed = sorted(p for p in set(before) | set(after) if before.get(p) != after.get(p))
    allowed = {str(Path(writes).parent), "a/b/work/out", "a/b/work/results"} if status == 0 else set()
    stray = [p for p in changed if not (status == 0 and (p == writes or p.startswith(writes + "/")))
             and not (p in allowed and after.get(p, ("dir",))[0] == "dir")]
    if stray:
        problems.append((1, f"wrote outside its output (exit {status}): {stray[:4]}"))
    if status == 0:
        for p in changed:
            full = sandbox / p
            if p in after and after[p][0] in ("file", "dir") and (p == writes or p.startswith(writes + "/")):
                mode = full.stat().st_mode & 0o777
                want = (0o777 if after[p][0] == "dir" else 0o666) & ~UMASK
                if mode != want:
                    problems.append((1, f"{p} has mode {mode:o}, expected {want:o}"))
                    break
        for p in changed:
            if p in after and p.endswith(".json") and p.startswith(writes):
                problems += [(4, m) for m in _json_problems(sandbox / p)]
        plan = sandbox / (writes if argv[0] == "plan" else f"{writes}/plan.npz")
        if argv[0] in ("plan", "run") and plan.is_file() and case.defect in (0, 3):
            problems += [(3, m) for m in _plan_problems(plan)]
    if case.check is not None and not escaped and status == 0 and status in expected:
        problems += [(case.defect, m) for m in case.check(work)]
    return problems


# ----------------------------------------------------------------------------------------------
# pytest


CASES = all_cases()


@pytest.mark.parametrize("case", CASES, ids=[c.id[:60] for c in CASES])
def test_the_cli_refuses_or_runs_each_fuzz_case_without_traceback_or_stray_writes(case, tmp_path):
    os.environ.setdefault("MUJOCO_GL", "egl")
    problems = run_case(case, tmp_path)
    assert not problems, "; ".join(f"[class {d}] {m}" for d, m in problems)


def test_the_fuzz_run_covers_every_defect_class_with_a_bounded_number_of_cases():
    targeted = [c.defect for c in CASES if c.defect]
    assert set(targeted) == set(DEFECTS)
    assert len(CASES) <= 400


# ----------------------------------------------------------------------------------------------
# counting mode: python tests/test_fuzz_cli.py [--timeout S]


def _count(timeout: float) -> int:
    """Run every case; print each failure and, per defect class, the cases with a problem of it."""
    import signal
    import tempfile
    import time

    def alarm(signum, frame):
        raise TimeoutError(f"case ran longer than {timeout:g} s")

    signal.signal(signal.SIGALRM, alarm)
    targeted = {d: [0, 0] for d in DEFECTS}  # [cases of the class, failed]
    mutants = {d: 0 for d in DEFECTS}
    n_mutants = failed_mutants = 0
    start = time.perf_counter()
    for case in CASES:
        with tempfile.TemporaryDirectory() as tmp:
            signal.setitimer(signal.ITIMER_REAL, timeout)
            try:
                problems = run_case(case, Path(tmp))
            except TimeoutError as exc:
                problems = [(case.defect or 2, f"hang: {exc}")]
            finally:
                signal.setitimer(signal.ITIMER_REAL, 0)
        classes = sorted({d for d, _ in problems})
        if case.defect:
            targeted[case.defect][0] += 1
            targeted[case.defect][1] += bool(problems)
        else:
            n_mutants += 1
            failed_mutants += bool(problems)
            for d in classes:
                mutants[d] += 1
        for d, message in problems:
            print(f"FAIL [{d}] {case.id[:70]}: {message[:160]}", flush=True)
    print(f"\n{len(CASES)} cases in {time.perf_counter() - start:.0f} s")
    for d, text in DEFECTS.items():
        print(f"class {d} ({text}): targeted {targeted[d][1]} of {targeted[d][0]} failed; "
              f"mutants with such a problem: {mutants[d]} of {n_mutants}")
    print(f"mutants failing: {failed_mutants} of {n_mutants}")
    return 0


if __name__ == "__main__":
    import tvdcm_ocp

    print(f"package: {Path(tvdcm_ocp.__file__).parent}")
    timeout = float(sys.argv[sys.argv.index("--timeout") + 1]) if "--timeout" in sys.argv else 120.0
    sys.exit(_count(timeout))
