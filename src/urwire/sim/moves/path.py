"""Path motions: rest-to-rest moves along a path planned from the end of the previous move."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

from urwire import kinematics
from urwire.kinematics import RobotModel
from urwire.sim.moves.base import ZERO6, Motion, Vec
from urwire.sim.moves.profile import Profile
from urwire.sim.moves.vectors import as_vec, ik


@dataclass(frozen=True)
class PathLimits:
    """How a path move runs: URScript's ``a``, ``v``, ``t`` and ``r`` of ``movej`` and the rest.

    ``a`` and ``v`` bound the leading joint (rad/s², rad/s) of a joint move and the TCP (m/s²,
    m/s) of a tool move; ``t`` > 0 makes the move take that long instead; ``r`` is the blend
    radius (m).
    """

    a: float
    v: float
    t: float = 0.0
    r: float = 0.0


@dataclass(frozen=True)
class Target:
    """Where a path move goes or passes through: six joint positions, or a TCP pose."""

    values: Vec
    joints: bool  # joint positions (rad); else a pose (base frame, rotation vector)

    def __post_init__(self) -> None:
        object.__setattr__(self, "values", as_vec(self.values, 6, "q" if self.joints else "pose"))

    def pose(self, model: RobotModel, tcp: Vec) -> Vec:
        """The TCP pose: the values, or the forward kinematics of the joint positions."""
        if self.joints:
            return kinematics.forward_kinematics(model, self.values, tcp)
        return self.values

    def q(self, model: RobotModel, q_near: Vec, tcp: Vec) -> Vec:
        """The joint positions: the values, or the inverse kinematics nearest ``q_near``."""
        return self.values if self.joints else ik(model, self.values, q_near, tcp)


class PathMotion(Motion):
    """A rest-to-rest move along a path planned from a start configuration."""

    def __init__(self, model: RobotModel, limits: PathLimits, tcp: Sequence[float]) -> None:
        super().__init__(model)
        self.limits = limits
        self.tcp = as_vec(tcp, 6, "tcp")
        self.blend_radius = max(0.0, limits.r)
        self.profile = Profile(0.0, 0.0, 0.0, 0.0, 0.0)
        self.elapsed = 0.0
        self.start_q: Vec = ZERO6
        self.end_q: Vec = ZERO6
        self.last_q: Vec = ZERO6
        self._waypoint: Vec | None = None

    def begin(self, q0: Sequence[float]) -> None:
        """Plan the path from ``q0`` (the arm at rest there). Raises :class:`MotionError`."""
        self.start_q = self.last_q = as_vec(q0, 6, "q")
        self.elapsed = 0.0
        self._plan(self.start_q)
        self._waypoint = kinematics.forward_kinematics(self.model, self.end_q, self.tcp)

    def _plan(self, q0: Vec) -> None:
        raise NotImplementedError

    def sample(self, t: float) -> tuple[Vec, Vec]:
        raise NotImplementedError

    def copy(self) -> PathMotion:
        """A fresh, unplanned motion with the same target and parameters."""
        raise NotImplementedError

    @property
    def duration(self) -> float:
        return self.profile.duration

    @property
    def finished(self) -> bool:
        return self.elapsed >= self.profile.duration

    @property
    def waypoint(self) -> Vec | None:
        return self._waypoint

    def advance(self, dt: float) -> tuple[Vec, Vec]:
        self.elapsed = min(self.elapsed + dt, self.profile.duration)
        q, qd = self.sample(self.elapsed)
        self.last_q = q
        return q, qd

    def remaining_distance(self) -> float:
        """TCP distance from where the move is now to its target position."""
        if self._waypoint is None:
            return math.inf
        here = kinematics.forward_kinematics(self.model, self.last_q, self.tcp)
        return math.dist(here[:3], self._waypoint[:3])

    def _profile(self, speed_bound: float, acc_bound: float, extent: float) -> None:
        """Set the profile of the unit path parameter from bounds per unit of the parameter.

        ``extent`` is the path's size in the units of the limits (the leading joint's angle, the
        TCP's distance or rotation): the limits per unit of the parameter are theirs over it.
        """
        limits = self.limits
        v, a = limits.v / extent, limits.a / extent
        if limits.t > 0.0:
            self.profile = Profile.timed(1.0, limits.t, a, speed_bound, acc_bound)
        else:
            self.profile = Profile.time_optimal(1.0, min(v, speed_bound), min(a, acc_bound))
