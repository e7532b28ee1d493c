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
