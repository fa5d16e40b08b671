"""Kinematics of one robot state, computed once and shared by every consumer.

Like pink's ``Configuration``: building it runs Pinocchio's forward kinematics and joint
Jacobians (and their time variation when q̇ is given) once; frame quantities are then read
from the data and cached per frame. Constraints and controllers take a ``Configuration``
instead of recomputing kinematics each.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from .robot import Robot

_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
_get_jacobian = pin.getFrameJacobian
_get_jacobian_dot = pin.getFrameJacobianTimeVariation
_joint_jacobians = pin.computeJointJacobians
_joint_jacobians_rates = pin.computeJointJacobiansTimeVariation
_frame_placements = pin.updateFramePlacements


class Configuration:
    """Robot state (q, q̇) with its frame kinematics cached.

    Args:
        robot: the robot model.
        q: configuration (nq,).
        dq: velocity (nv,), needed for :meth:`frame_jacobian_dot`; ``None`` for statics.
        check: validate shapes and finiteness (turn off only in inner loops that did).
    """

    __slots__ = ("_cache", "dq", "q", "robot")

    def __init__(self, robot: Robot, q, dq=None, check: bool = True) -> None:
        self.robot = robot
        if check:
            q = robot.check_q(q)
            dq = None if dq is None else robot.check_dq(dq)
        self.q = q
        self.dq = dq
        self._cache: dict[tuple[str, int], np.ndarray] = {}
        self._compute()

    def _compute(self) -> None:
        robot = self.robot
        model, data = robot.model, robot.data
        if self.dq is None:
            _joint_jacobians(model, data, self.q)
        else:
            _joint_jacobians_rates(model, data, self.q, self.dq)
        _frame_placements(model, data)
        robot._kinematics_owner = self

    def _data(self) -> pin.Data:
        # Another Configuration (or a Robot method) may have used the shared data since.
        if self.robot._kinematics_owner is not self:
            self._compute()
        return self.robot.data

    def frame_placement(self, frame: str | int) -> pin.SE3:
        """World placement of a frame (a copy)."""
        fid = frame if isinstance(frame, int) else self.robot.frame_id(frame)
        return pin.SE3(self._data().oMf[fid])

    def frame_position(self, frame: str | int) -> np.ndarray:
        """World position of a frame's origin (3,)."""
        fid = frame if isinstance(frame, int) else self.robot.frame_id(frame)
        key = ("p", fid)
        p = self._cache.get(key)
        if p is None:
            if self.robot._kinematics_owner is not self:
                self._compute()
            p = self._cache[key] = self.robot._frame_views(fid)[0].copy()
        return p

    def frame_rotation(self, frame: str | int) -> np.ndarray:
        """World orientation of a frame (3×3)."""
        fid = frame if isinstance(frame, int) else self.robot.frame_id(frame)
        key = ("R", fid)
        R = self._cache.get(key)
        if R is None:
            if self.robot._kinematics_owner is not self:
                self._compute()
            R = self._cache[key] = self.robot._frame_views(fid)[1].copy()
        return R

    def frame_jacobian(self, frame: str | int) -> np.ndarray:
        """Frame Jacobian (6×nv, linear rows first, LOCAL_WORLD_ALIGNED)."""
        fid = frame if isinstance(frame, int) else self.robot.frame_id(frame)
        key = ("J", fid)
        J = self._cache.get(key)
        if J is None:
            J = self._cache[key] = _get_jacobian(self.robot.model, self._data(), fid, _LWA)
        return J

    def frame_jacobian_dot(self, frame: str | int) -> np.ndarray:
        """Time variation of :meth:`frame_jacobian` along q̇ (6×nv, LOCAL_WORLD_ALIGNED)."""
        if self.dq is None:
            raise ValueError("frame_jacobian_dot needs a Configuration built with dq")
        fid = frame if isinstance(frame, int) else self.robot.frame_id(frame)
        key = ("dJ", fid)
        dJ = self._cache.get(key)
        if dJ is None:
            dJ = self._cache[key] = _get_jacobian_dot(self.robot.model, self._data(), fid, _LWA)
        return dJ
