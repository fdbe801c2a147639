"""The planner's own model plant and the kinematics a tick reads from it.

A planner never reads the simulator's plant context: it owns a model plant (from the robot description)
and a context of its own, set from the ``state`` input. Positions are set only where a tick first reads
kinematics, velocities only where it reads a velocity, so a tick that needs neither costs nothing. The CoM and its
velocity come from the compiled kinematic tree (:func:`drake_lipm.robot.rigid_body.tree_com`), both in one call
a tick.
"""

from __future__ import annotations

import math

import numpy as np

from drake_lipm.errors import StateNotFinite
from drake_lipm.lipm.planar import yaw_of
from drake_lipm.robot.description import RobotDescription, make_model_plant, nominal_positions
from drake_lipm.robot.rigid_body import tree_com, tree_from_plant, tree_work

LANDING_HEIGHT_M = 0.002
"""A sole whose centre is higher than this is not landing, whatever its lowest corner (a toe that scuffs)."""


class ModelQueries:
    """Sole poses, sole-corner heights and the CoM of the robot in the state last given to :meth:`set_state`.

    Args:
        robot: The robot description.
        initial_positions: Generalized positions before the first state (default: the nominal posture).
    """

    def __init__(self, robot: RobotDescription, initial_positions: np.ndarray | None = None):
        self.plant, self.model = make_model_plant(robot)
        plant = self.plant
        self.context = plant.CreateDefaultContext()
        self.nq, self.nv = plant.num_positions(), plant.num_velocities()
        q0 = nominal_positions(plant, self.model, robot) if initial_positions is None else initial_positions
        plant.SetPositions(self.context, q0)
        self.mass_kg = plant.CalcTotalMass(self.context)
        self._soles = {s: plant.GetFrameByName(f.sole_frame, self.model) for s, f in robot.feet.items()}
        self._points = robot.contact_points_m.T.copy()
        self._radius = robot.foot_radius_m
        """A point foot's contact is this far below its sole frame (0 for soles)."""
        self._x = None
        self._positions_stale = False
        tree = tree_from_plant(plant, self.model, (self._soles["left"], self._soles["right"]))
        self._tree, self._tree_work = tuple(tree), tuple(tree_work(tree))
        self._com, self._com_velocity = np.zeros(3), np.zeros(3)
        self._com_stale = True

    def set_state(self, x: np.ndarray) -> None:
        """This tick's plant state [q; v]; the model is updated lazily, where a query first needs it."""
        self._x, self._positions_stale, self._com_stale = x, True, True

    def _set_positions(self) -> None:
        if self._positions_stale:
            q = self._x[: self.nq]
            if not np.isfinite(q).all():  # Drake would stop the process on it
                raise StateNotFinite("the plant state is not finite (the simulation diverged)")
            self.plant.SetPositions(self.context, q)
            self._positions_stale = False

    def set_velocities(self) -> None:
        """Set the model's positions and velocities from this tick's state."""
        self._set_positions()
        v = self._x[self.nq :]
        if not np.isfinite(v).all():
            raise StateNotFinite("the plant state is not finite (the simulation diverged)")
        self.plant.SetVelocities(self.context, v)

    def sole_pose(self, side: str) -> np.ndarray:
        """(x, y, yaw) of a sole frame in the world, m and rad."""
        self._set_positions()
        pose = self._soles[side].CalcPoseInWorld(self.context)
        p = pose.translation()
        return np.array([p[0], p[1], yaw_of(pose.rotation().matrix())])

    def lowest_corner_m(self, side: str) -> float:
        """Height of the lowest sole contact point, or +inf while the sole centre is above LANDING_HEIGHT_M."""
        self._set_positions()
        pose = self._soles[side].CalcPoseInWorld(self.context).GetAsMatrix34()
        if pose[2, 3] - self._radius > LANDING_HEIGHT_M:  # a point foot's sole frame is its sphere's centre
            return math.inf
        return float((pose[2, :3] @ self._points).min()) + float(pose[2, 3]) - self._radius

    def _com_state(self) -> None:
        if self._com_stale:
            if not np.isfinite(self._x).all():
                raise StateNotFinite("the plant state is not finite (the simulation diverged)")
            tree_com(self._x, self._tree, self._tree_work, self._com, self._com_velocity)
            self._com_stale = False

    def com_m(self) -> np.ndarray:
        """(3,) CoM position in the world."""
        if self._x is None:  # before the first state: the initial positions
            return self.plant.CalcCenterOfMassPositionInWorld(self.context)
        self._com_state()
        return self._com.copy()

    def com_velocity_mps(self) -> np.ndarray:
        """(3,) CoM velocity in the world."""
        if self._x is None:
            return np.zeros(3)
        self._com_state()
        return self._com_velocity.copy()
