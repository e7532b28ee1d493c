"""The humanoids that ship (offline, in example-robot-data), by the name a config gives them."""

from __future__ import annotations

from tvdcm_ocp.errors import ConfigError
from tvdcm_ocp.robot.description import RobotDescription
from tvdcm_ocp.robot.g1 import G1
from tvdcm_ocp.robot.icub import ICUB
from tvdcm_ocp.robot.romeo import ROMEO
from tvdcm_ocp.robot.talos import TALOS

NAMED_ROBOTS: dict[str, RobotDescription] = {d.name: d for d in (TALOS, G1, ICUB, ROMEO)}
DEFAULT_ROBOT = TALOS  # the robot of a config without a robot section
REFERENCE_ROBOT = TALOS  # the robot the toolbox's defaults were tuned on (robot.scaling carries them over)


def named_robot(name: str, field: str = "robot") -> RobotDescription:
    """The description of a shipped robot; ConfigError listing the names otherwise."""
    try:
        return NAMED_ROBOTS[name]
    except KeyError:
        raise ConfigError(field, f"unknown robot {name!r}; named robots: {', '.join(NAMED_ROBOTS)} "
                                 "(or describe yours: urdf, feet, posture)") from None
