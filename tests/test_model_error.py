"""Model error changes MuJoCo's robot and floor exactly as stated, and never the controller's model."""

import mujoco
import numpy as np
import pytest

from tvdcm_ocp.errors import ConfigError
from tvdcm_ocp.references.terrain import Terrain
from tvdcm_ocp.robot.mjcf import SimConfig, build_mujoco_model
from tvdcm_ocp.robot.model_error import ModelError, apply_model_error
from tvdcm_ocp.robot.state_map import pinocchio_to_mujoco
from tvdcm_ocp.robot.talos import load_talos
from tvdcm_ocp.sim.mujoco_sim import Simulator


@pytest.fixture(scope="module")
def robot():
    return load_talos()


def simulated(robot, error: ModelError) -> Simulator:
    qpos, _ = pinocchio_to_mujoco(robot.q_standing, np.zeros(robot.model.nv))
    model = apply_model_error(build_mujoco_model(robot, Terrain((), 0.8), SimConfig()), error, qpos)
    sim = Simulator(robot, model)
    sim.reset(robot.q_standing)
    return sim


def test_mass_scale_changes_the_simulated_mass_and_keeps_the_com(robot):
    nominal, heavy = simulated(robot, ModelError()), simulated(robot, ModelError(mass_scale=1.1))
    assert mujoco.mj_getTotalmass(heavy.model) == pytest.approx(1.1 * robot.mass, rel=1e-12)
    assert np.abs(heavy.com() - nominal.com()).max() <= 1e-12
    assert robot.mass == pytest.approx(90.272192, abs=1e-6), "the controller's model is untouched"


def test_a_com_offset_moves_the_simulated_com_by_exactly_that_in_the_standing_posture(robot):
    nominal = simulated(robot, ModelError()).com()
    for offset in ((0.02, 0.0, 0.0), (0.0, -0.02, 0.0), (0.01, 0.01, 0.0)):
        moved = simulated(robot, ModelError(mass_scale=0.9, com_offset=offset)).com()
        assert np.abs(moved - nominal - np.array(offset)).max() <= 1e-12


def test_friction_is_set_on_every_geom(robot):
    sim = simulated(robot, ModelError(friction=0.4))
    assert np.all(sim.model.geom_friction[:, 0] == 0.4)


@pytest.mark.parametrize("kwargs, field", [({"mass_scale": 3.0}, "model_error.mass_scale"),
                                           ({"com_offset": (0.2, 0, 0)}, "model_error.com_offset"),
                                           ({"friction": 0.0}, "model_error.friction")])
def test_an_implausible_model_error_names_its_field(kwargs, field):
    with pytest.raises(ConfigError) as exc:
        ModelError(**kwargs)
    assert exc.value.field == field


def _body_inertia_world(model: mujoco.MjModel, data: mujoco.MjData, b: int) -> np.ndarray:
    """(3, 3) rotational inertia of body b about its CoM, world frame, from MuJoCo's principal form."""
    R = data.ximat[b].reshape(3, 3)
    return R @ np.diag(model.body_inertia[b]) @ R.T


@pytest.mark.parametrize("mass, position", [(9.0, (-0.1, 0.0, 0.1)), (-9.0, (0.0, 0.0, 0.164)), (2.5, (0.03, -0.2, 0.0))])
def test_a_payload_is_a_point_mass_on_one_body_and_nothing_else_changes(robot, mass, position):
    nominal = simulated(robot, ModelError())
    loaded = simulated(robot, ModelError(payload_mass=mass, payload_body="torso_2_link", payload_position=position))
    b = mujoco.mj_name2id(loaded.model, mujoco.mjtObj.mjOBJ_BODY, "torso_2_link")
    assert mujoco.mj_getTotalmass(loaded.model) == pytest.approx(robot.mass + mass, rel=1e-12)
    others = np.arange(nominal.model.nbody) != b
    assert np.array_equal(loaded.model.body_mass[others], nominal.model.body_mass[others])
    d0, d1 = nominal.data, loaded.data
    mujoco.mj_kinematics(nominal.model, d0)
    mujoco.mj_kinematics(loaded.model, d1)
    mujoco.mj_comPos(nominal.model, d0)
    mujoco.mj_comPos(loaded.model, d1)
    R, origin = d0.xmat[b].reshape(3, 3), d0.xpos[b]
    r = origin + R @ np.asarray(position)  # the payload in the world
    m0, c0 = nominal.model.body_mass[b], d0.xipos[b]
    expected_com = (robot.mass * nominal.com() + mass * r) / (robot.mass + mass)
    np.testing.assert_allclose(loaded.com(), expected_com, atol=1e-12)
    # the body's inertia about its new CoM: the old body's and the point's, moved there (parallel axes)
    c1 = d1.xipos[b]
    expected = _body_inertia_world(nominal.model, d0, b)
    for m, p in ((m0, c0), (mass, r)):
        e = p - c1
        expected = expected + m * (e @ e * np.eye(3) - np.outer(e, e))
    np.testing.assert_allclose(_body_inertia_world(loaded.model, d1, b), expected, atol=1e-10)


def test_a_payload_on_a_body_the_robot_lacks_names_the_closest(robot):
    with pytest.raises(ConfigError) as exc:
        simulated(robot, ModelError(payload_mass=1.0, payload_body="torso_link"))
    assert exc.value.field == "model_error.payload.body" and "torso_1_link" in exc.value.reason


def test_removing_more_than_a_body_has_is_refused(robot):
    with pytest.raises(ConfigError) as exc:
        simulated(robot, ModelError(payload_mass=-17.0, payload_body="torso_2_link"))
    assert exc.value.field == "model_error.payload.mass" and "at most" in exc.value.reason
    with pytest.raises(ConfigError, match="not a rigid body"):  # a point taken far from the body's CoM
        simulated(robot, ModelError(payload_mass=-9.0, payload_body="torso_2_link", payload_position=(-0.1, 0, 0.1)))


@pytest.mark.parametrize("kwargs, field", [({"payload_mass": 60.0, "payload_body": "b"}, "model_error.payload.mass"),
                                           ({"payload_mass": 1.0}, "model_error.payload.body"),
                                           ({"payload_position": (2.0, 0, 0)}, "model_error.payload.position")])
def test_an_implausible_payload_names_its_field(kwargs, field):
    with pytest.raises(ConfigError) as exc:
        ModelError(**kwargs)
    assert exc.value.field == field
