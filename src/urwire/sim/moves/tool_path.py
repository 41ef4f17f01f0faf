"""Moves whose TCP follows a path in tool space: ``movel``/``movep`` (a line), ``movec`` (arc)."""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from urwire import kinematics
from urwire.kinematics import RobotModel
from urwire.sim.moves.base import ZERO6, MotionError, Vec
from urwire.sim.moves.path import PathLimits, PathMotion, Target
from urwire.sim.moves.profile import Profile
from urwire.sim.moves.vectors import (
    EPS,
    check_jump,
    check_limits,
    ik,
    joint_speeds,
    norm3,
    relative_rotvec,
    rotate,
    scale,
    sub,
)


class ToolPath(PathMotion):
    """A move whose TCP follows a path in tool space; inverse kinematics every step."""

    def __init__(self, model: RobotModel, limits: PathLimits, tcp: Sequence[float]) -> None:
        super().__init__(model, limits, tcp)
        self.p0: Vec = ZERO6

    def _geometry(self, p0: Vec, q0: Vec) -> tuple[float, float]:
        """Set up the path from ``p0``; return its length [m] and rotation angle [rad]."""
        raise NotImplementedError

    def pose_at(self, s: float) -> Vec:
        raise NotImplementedError

    def twist_at(self, s: float) -> Vec:
        """The TCP twist per unit of the path parameter (base frame)."""
        raise NotImplementedError

    def _plan(self, q0: Vec) -> None:
        m = self.model
        self.p0 = kinematics.forward_kinematics(m, q0, self.tcp)
        length, angle = self._geometry(self.p0, q0)
        extent = max(length, angle)
        if extent <= 1e-12:
            self.end_q = q0
            self.profile = Profile(0.0, 0.0, 0.0, 0.0, 0.0)
            return
        # Sample the path: it must be reachable, and the joint speed per unit of the path
        # parameter bounds how fast the parameter may move within the joint limits.
        n = min(64, max(8, math.ceil(length / 0.02), math.ceil(angle / 0.1)))
        previous = q0
        worst = [0.0] * 6
        for k in range(1, n + 1):
            q = ik(m, self.pose_at(k / n), previous, self.tcp)
            for i in range(6):
                worst[i] = max(worst[i], abs(q[i] - previous[i]) * n)
            previous = q
        check_limits(m, previous, self.kind)
        self.end_q = previous
        speed_bound = min(
            (m.max_joint_speed[i] / w for i, w in enumerate(worst) if w > EPS), default=math.inf
        )
        acc_bound = min(
            (m.max_joint_acceleration[i] / w for i, w in enumerate(worst) if w > EPS),
            default=math.inf,
        )
        self._profile(speed_bound, acc_bound, extent)

    def sample(self, t: float) -> tuple[Vec, Vec]:
        if t >= self.profile.duration:
            return self.end_q, ZERO6
        s, ds = self.profile.at(t)
        q = ik(self.model, self.pose_at(s), self.last_q, self.tcp)
        check_jump(self.last_q, q, self.kind)
        if ds == 0.0:
            return q, ZERO6
        return q, joint_speeds(self.model, q, scale(self.twist_at(s), ds), self.tcp)


class LinearMove(ToolPath):
    """``movel``/``movep``: straight TCP line, orientation interpolated on the shortest arc."""

    kind = "movel"

    def __init__(
        self,
        model: RobotModel,
        target: Target,
        limits: PathLimits,
        tcp: Sequence[float] = ZERO6,
        *,
        process: bool = False,
    ) -> None:
        super().__init__(model, limits, tcp)
        self.target = target
        self.process = process
        self.kind = "movep" if process else "movel"
        self.p1: Vec = ZERO6
        self._w_base: Vec = (0.0, 0.0, 0.0)

    def copy(self) -> LinearMove:
        return LinearMove(self.model, self.target, self.limits, self.tcp, process=self.process)

    def _geometry(self, p0: Vec, q0: Vec) -> tuple[float, float]:
        self.p1 = self.target.pose(self.model, self.tcp)
        w = relative_rotvec(p0, self.p1)
        self._w_base = rotate(p0, w)
        return math.dist(p0[:3], self.p1[:3]), norm3(w)

    def pose_at(self, s: float) -> Vec:
        return kinematics.interpolate_pose(self.p0, self.p1, s)

    def twist_at(self, s: float) -> Vec:
        return (*sub(self.p1[:3], self.p0[:3]), *self._w_base)


class CircularMove(ToolPath):
    """``movec``: TCP on the circular arc from the start through ``via`` to ``target``.

    ``mode`` 0 interpolates the orientation from the start to the target pose; 1 keeps it fixed
    relative to the arc's tangent (it turns with the arc).
    """

    kind = "movec"

    def __init__(
        self,
        model: RobotModel,
        via: Target,
        target: Target,
        limits: PathLimits,
        mode: int = 0,
        tcp: Sequence[float] = ZERO6,
    ) -> None:
        super().__init__(model, limits, tcp)
        if mode not in (0, 1):
            raise MotionError(f"movec: mode must be 0 or 1, got {mode!r}")
        if limits.t:
            raise MotionError(f"movec takes no time t, got {limits.t!r}")
        self.via = via
        self.target = target
        self.mode = mode
        self._center: Vec = (0.0, 0.0, 0.0)
        self._radius = 0.0
        self._u: Vec = (0.0, 0.0, 0.0)
        self._v: Vec = (0.0, 0.0, 0.0)
        self._normal: Vec = (0.0, 0.0, 1.0)
        self._arc = 0.0
        self._p1: Vec = ZERO6
        self._w_base: Vec = (0.0, 0.0, 0.0)

    def copy(self) -> CircularMove:
        return CircularMove(self.model, self.via, self.target, self.limits, self.mode, self.tcp)

    def _geometry(self, p0: Vec, q0: Vec) -> tuple[float, float]:
        a = np.asarray(p0[:3])
        b = np.asarray(self.via.pose(self.model, self.tcp)[:3])
        target = self.target.pose(self.model, self.tcp)
        c = np.asarray(target[:3])
        normal = np.cross(b - a, c - b)
        size = float(np.linalg.norm(normal))
        if size < 1e-9 * max(1e-3, float(np.linalg.norm(c - a)) ** 2):
            raise MotionError("movec: the start, via and target positions lie on one line")
        normal /= size
        ea, eb = a - c, b - c
        cross = np.cross(ea, eb)
        center = c + np.cross(float(ea @ ea) * eb - float(eb @ eb) * ea, cross) / (
            2.0 * float(cross @ cross)
        )
        radius = float(np.linalg.norm(a - center))
        u = (a - center) / radius
        v = np.cross(normal, u)
        rel = c - center
        arc = math.atan2(float(v @ rel), float(u @ rel)) % (2.0 * math.pi)
        self._center = tuple(float(x) for x in center)
        self._radius, self._arc = radius, arc
        self._u, self._v = tuple(float(x) for x in u), tuple(float(x) for x in v)
        self._normal = tuple(float(x) for x in normal)
        if self.mode == 0:
            self._p1 = target
            w = relative_rotvec(p0, target)
            self._w_base = rotate(p0, w)
            angle = norm3(w)
        else:
            self._w_base = scale(self._normal, arc)
            angle = arc
            self._p1 = (*target[:3], *p0[3:])
        return radius * arc, angle

    def pose_at(self, s: float) -> Vec:
        phi = self._arc * s
        cos, sin = math.cos(phi), math.sin(phi)
        position = tuple(
            c + self._radius * (cos * u + sin * v)
            for c, u, v in zip(self._center, self._u, self._v, strict=True)
        )
        if self.mode == 0:
            orientation = kinematics.interpolate_pose(self.p0, self._p1, s)
        else:
            turn = (0.0, 0.0, 0.0, *scale(self._normal, phi))
            orientation = kinematics.pose_add(turn, (0.0, 0.0, 0.0, *self.p0[3:]))
        return (*position, *orientation[3:])

    def twist_at(self, s: float) -> Vec:
        phi = self._arc * s
        k = self._radius * self._arc
        linear = tuple(
            k * (-math.sin(phi) * u + math.cos(phi) * v)
            for u, v in zip(self._u, self._v, strict=True)
        )
        return (*linear, *self._w_base)
