"""``tvdcm plan`` on every shipped planning config writes a complete, finite plan file."""

from pathlib import Path

import numpy as np
import pytest

from tvdcm_ocp.experiments.cli import main

ROOT = Path(__file__).resolve().parents[1]
PLAN_CONFIGS = sorted(p for p in (ROOT / "configs").glob("*.yaml") if "kind: plan" in p.read_text())
VECTORS = ("zmp", "ecmp", "vrp", "dcm", "dcm_dot", "com", "com_dot", "force", "com_height_ref")
SCALARS = ("omega", "omega_dot", "alpha", "phase")


def test_there_are_shipped_planning_configs():
    assert {"fig4_stairs_turn", "flat_walk", "stairs_up", "turning"} <= {p.stem for p in PLAN_CONFIGS}


@pytest.mark.parametrize("path", PLAN_CONFIGS, ids=lambda p: p.stem)
def test_plan_command_writes_every_documented_key_with_the_right_shape(path, tmp_path):
    out = tmp_path / "plan.npz"
    assert main(["plan", str(path), "--out", str(out)]) == 0
    with np.load(out) as data:
        t = data["t"]
        n = t.size
        assert n > 100 and np.allclose(np.diff(t), data["dt"])
        for key in VECTORS:
            assert data[key].shape == (n, 3), key
            assert np.all(np.isfinite(data[key])), key
        for key in SCALARS:
            assert data[key].shape == (n,), key
            assert np.all(np.isfinite(data[key])), key
        assert set(np.unique(data["phase"])) == {0, 1}
        assert float(data["mass"]) > 0


def test_run_writes_figures_metrics_plan_and_config_copy(tmp_path):
    assert main(["run", str(ROOT / "configs" / "fig4_stairs_turn.yaml"), "--results", str(tmp_path), "--quiet"]) == 0
    out = tmp_path / "fig4_stairs_turn"
    for name in ("config.yaml", "plan.npz", "metrics.json", "fig2_height_frequency.png", "fig4_plan_3d.png",
                 "fig5_constant_vs_time_varying.png"):
        assert (out / name).stat().st_size > 0, name
