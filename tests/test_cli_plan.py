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


def _write(tmp_path, text):
    path = tmp_path / "c.yaml"
    path.write_text(text)
    return path


FLAT = """
name: t
kind: plan
footsteps: {generator: {type: flat, n_steps: 2, stride: 0.2}}
planner: {dt: 0.005%s}
%s
"""


def test_plan_file_is_blended_with_the_mpc_from_the_standing_state_by_default(tmp_path):
    out = tmp_path / "p.npz"
    assert main(["plan", str(_write(tmp_path, FLAT % ("", ""))), "--out", str(out)]) == 0
    with np.load(out) as d:
        n = int(d["mpc_samples"])
        assert n == 101  # N = 100 steps: samples 0 .. 100
        np.testing.assert_allclose(d["dcm"][0], d["com"][0], atol=1e-12)  # starts from the CoM at rest
        np.testing.assert_allclose(d["dcm_dot"][0], 0.0, atol=1e-12)
        assert np.linalg.norm(d["dcm_rk2"][0] - d["dcm"][0]) > 1e-3  # the reverse-time plan alone jumps
        assert np.linalg.norm(d["dcm"][n - 1] - d["dcm_rk2"][n - 1]) < 1e-5  # and the MPC lands on it
        np.testing.assert_array_equal(d["dcm"][n:], d["dcm_rk2"][n:])
        for key in ("dcm_rk2", "dcm_dot_rk2", "vrp_rk2"):
            assert d[key].shape == d["dcm"].shape


def test_mpc_off_writes_the_reverse_time_plan_alone(tmp_path):
    out = tmp_path / "p.npz"
    assert main(["plan", str(_write(tmp_path, FLAT % ("", "mpc: false"))), "--out", str(out)]) == 0
    with np.load(out) as d:
        assert "dcm_rk2" not in d.files and "mpc_samples" not in d.files


def test_mpc_options_are_validated_with_their_path(tmp_path, capsys):
    cfg = _write(tmp_path, FLAT % ("", "mpc: {horizon: 900}"))
    assert main(["plan", str(cfg), "--out", str(tmp_path / "p.npz")]) == 2
    assert "mpc.horizon: window of N = 900 steps" in capsys.readouterr().err
    cfg = _write(tmp_path, FLAT % ("", "mpc: {input_weight: -1}"))
    assert main(["plan", str(cfg), "--out", str(tmp_path / "p.npz")]) == 2
    assert "mpc.input_weight: must be positive" in capsys.readouterr().err
    cfg = _write(tmp_path, FLAT % ("", "initial: {dcm: sitting}"))
    assert main(["plan", str(cfg), "--out", str(tmp_path / "p.npz")]) == 2
    assert "initial.dcm: must be 'standing', 'plan' or [x, y, z]; got 'sitting'" in capsys.readouterr().err
    assert not (tmp_path / "p.npz").exists()


@pytest.mark.parametrize("mpc", ["", "mpc: false", "initial: {dcm: [0.02, 0.01, 0.85], dcm_velocity: [0.1, 0, 0]}"])
def test_the_casadi_vm_backend_writes_the_same_plan_as_numpy(tmp_path, mpc):
    files = {}
    for backend in ("numpy", "vm"):
        out = tmp_path / f"{backend}.npz"
        cfg = _write(tmp_path, FLAT % (f", backend: {backend}", mpc))
        assert main(["plan", str(cfg), "--out", str(out)]) == 0
        files[backend] = dict(np.load(out))
    assert files["numpy"].keys() == files["vm"].keys()
    for key in ("omega", "vrp", "dcm", "dcm_dot", "com", "force"):
        scale = np.abs(files["numpy"][key]).max()
        # 1e-12 relative without MPC; eq. 19 (cond ~ 1e7) amplifies rounding to ~1e-11 with it
        tol = 1e-12 if "false" in mpc else 1e-9
        np.testing.assert_allclose(files["vm"][key], files["numpy"][key], rtol=0, atol=tol * scale, err_msg=key)
