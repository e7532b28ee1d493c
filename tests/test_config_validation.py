"""Every bad input gets a one-line error naming the field; the CLI exits with 2 and writes nothing."""

import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from tvdcm_ocp.errors import ConfigError, InadmissiblePlanError
from tvdcm_ocp.experiments.cli import main
from tvdcm_ocp.experiments.planning import plan_from_config
from tvdcm_ocp.experiments.schema import Section

BASE = {
    "name": "t",
    "kind": "plan",
    "footsteps": {"generator": {"type": "flat", "n_steps": 2, "stride": 0.2}},
    "planner": {"dt": 0.005},
}


def _with(path: str, value):
    import copy

    cfg = copy.deepcopy(BASE)
    *parents, leaf = path.split(".")
    node = cfg
    for p in parents:
        node = node.setdefault(p, {})
    node[leaf] = value
    return cfg


def _explicit(steps, initial=None):
    cfg = {k: v for k, v in BASE.items() if k != "footsteps"}
    cfg["footsteps"] = {"initial": initial or {"left": [0, 0.1, 0, 0], "right": [0, -0.1, 0, 0]}, "steps": steps}
    return cfg


def _step(side, x, y, z=0.0, ds=0.33, ss=0.67):
    return {"side": side, "position": [x, y, z], "ds_duration": ds, "ss_duration": ss}


CASES = [
    (_with("footsteps.generator.bogus", 1), ConfigError, r"footsteps\.generator\.bogus: unknown key"),
    (_with("planner.dtt", 0.01), ConfigError, r"planner\.dtt: unknown key"),
    (_with("extra", 1), ConfigError, r"^extra: unknown key"),
    (_with("planner.dt", "fast"), ConfigError, r"planner\.dt: must be a number, got str"),
    (_with("footsteps.generator.n_steps", 2.5), ConfigError, r"footsteps\.generator\.n_steps: must be an integer"),
    (_with("planner.dt", -0.005), ConfigError, r"planner\.dt: must be positive, got -0.005"),
    (_with("footsteps.generator.ss_duration", 0.0), ConfigError, r"footsteps\.generator\.ss_duration: must be positive"),
    (_with("planner.com_height", float("nan")), ConfigError, r"planner\.com_height: must be finite, got nan"),
    (_with("footsteps.generator.stride", float("inf")), ConfigError, r"footsteps\.generator\.stride: must be finite"),
    (_with("planner.omega_mode", "magic"), ConfigError, r"planner\.omega_mode: must be one of time_varying, constant"),
    (_explicit([_step("right", 0.3, -0.1, ds=-1.0)]), ConfigError, r"footsteps\.steps\[0\]\.ds_duration: must be positive"),
    (_explicit([_step("right", 0.05, 0.05)]), ConfigError, r"footsteps\.steps\[0\]: right sole overlaps the left \(stance\) sole"),
    (_explicit([], {"left": [0, 0.03, 0, 0], "right": [0, -0.03, 0, 0]}), ConfigError,
     r"footsteps\.initial: left and right soles overlap"),
    (_explicit([_step("up", 0.3, -0.1)]), ConfigError, r"footsteps\.steps\[0\]\.side: must be one of left, right"),
    (_explicit([_step("right", 0.3, -0.1, z=float("nan"))]), ConfigError, r"footsteps\.steps\[0\]\.position\[2\]: must be finite"),
    # a 0.5 m block under a CoM planned only 0.2 m above the stance foot: out of a leg's reach
    ({**_explicit([_step("right", 0.3, -0.1, z=0.5), _step("left", 0.6, 0.1, z=0.5)]), "planner": {"com_height": 0.2}},
     ConfigError, r"footsteps\.steps\[0\]\.position: the foothold is .* beyond a leg's reach; at most 0\.2 m"),
    # a 0.4 m drop in a 0.25 s single support: the nominal CoM falls faster than gravity
    (_explicit([_step("right", 0.3, -0.1, z=-0.4), _step("left", 0.6, 0.1, z=-0.4, ss=0.25)]), InadmissiblePlanError,
     r"footsteps\.steps\[1\]\.ss_duration: CoM descends faster than free fall \(zdd = -\d+\.\d+ m/s\^2 <= -g\)"),
    (_with("footsteps.generator.type", "moonwalk"), ConfigError, r"footsteps\.generator\.type: must be one of"),
    (_with("footsteps.sole", {"heel": 0.1, "toe": -0.1}), ConfigError, r"footsteps\.sole\.toe: must be positive"),
    (_with("planner.zmp", {"ss_end": 0.5}), ConfigError, r"zmp\.ss_end: offset 0\.5 m leaves the sole"),
]


@pytest.mark.parametrize("cfg,exc,pattern", CASES, ids=[c[2][:40] for c in CASES])
def test_bad_config_raises_a_one_line_error_naming_the_field(cfg, exc, pattern):
    with pytest.raises(exc, match=pattern) as info:
        plan_from_config(Section(cfg, ""))
    assert "\n" not in str(info.value)


def test_cli_exits_with_status_2_and_writes_nothing_for_a_bad_config(tmp_path, capsys):
    cfg_path = tmp_path / "bad.yaml"
    cfg_path.write_text(yaml.safe_dump(_with("planner.dt", 0.0)))
    out = tmp_path / "plan.npz"
    assert main(["plan", str(cfg_path), "--out", str(out)]) == 2
    assert main(["run", str(cfg_path), "--results", str(tmp_path / "results")]) == 2
    err = capsys.readouterr().err
    assert "planner.dt: must be positive, got 0" in err and "Traceback" not in err
    assert not out.exists() and not (tmp_path / "results").exists()


def test_installed_console_script_reports_errors_with_status_2(tmp_path):
    cfg_path = tmp_path / "bad.yaml"
    cfg_path.write_text("footsteps: [1, 2\n")
    proc = subprocess.run([sys.executable, "-m", "tvdcm_ocp.experiments.cli", "plan", str(cfg_path), "--out",
                           str(tmp_path / "p.npz")], capture_output=True, text=True, cwd=Path(__file__).parents[1])
    assert proc.returncode == 2
    assert "invalid YAML" in proc.stderr and "Traceback" not in proc.stderr
