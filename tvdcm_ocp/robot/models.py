"""The robot models a batch of runs shares (a sweep's cases, a walk and its variants): each
description's Pinocchio model is built once, by its owner's :class:`RobotModels`, not per run.

A model is found by value, never by identity: the key is the description itself (a frozen
dataclass, equal descriptions are one robot) and its files' (path, modification time, size), so a
URDF or SRDF edited between two runs is read again. The robots are shared, not copied: nothing
downstream writes into a :class:`~tvdcm_ocp.robot.model.Robot` (callers copy ``q_standing`` before
changing it; the MuJoCo model, which model errors do change, is built per run).
"""

from __future__ import annotations

from tvdcm_ocp.robot.description import RobotDescription
from tvdcm_ocp.robot.files import description_file
from tvdcm_ocp.robot.model import Robot, load_robot

MAX_ROBOTS = 8  # a sweep over robots holds a few; the oldest model goes first beyond this


def file_stamps(description: RobotDescription) -> tuple[tuple[str, int, int], ...]:
    """(path, mtime [ns], size [bytes]) of the description's URDF and SRDF (ConfigError if missing)."""
    files = [description_file(description.urdf, description.package, "robot.urdf")]
    if description.srdf is not None:
        files.append(description_file(description.srdf, description.package, "robot.srdf"))
    return tuple((str(p.resolve()), (s := p.stat()).st_mtime_ns, s.st_size) for p in files)


class RobotModels:
    """Robots by description, each built once while its files stay unchanged.

    ``get(description)`` is :func:`load_robot` (the same errors) for a description it has not seen;
    ``builds`` counts the models built (what the cache saves is visible, e.g. in tests)."""

    def __init__(self, max_robots: int = MAX_ROBOTS):
        if max_robots < 1:
            raise ValueError(f"max_robots must be >= 1, got {max_robots}")
        self._max = max_robots
        self._robots: dict[tuple, Robot] = {}
        self.builds = 0

    def get(self, description: RobotDescription) -> Robot:
        key = (description, file_stamps(description))
        robot = self._robots.get(key)
        if robot is None:
            robot = load_robot(description)
            self.builds += 1
            stale = [k for k in self._robots if k[0] == description]  # the same robot, its files since edited
            for k in stale:
                del self._robots[k]
            if len(self._robots) >= self._max:
                del self._robots[next(iter(self._robots))]
            self._robots[key] = robot
        return robot
