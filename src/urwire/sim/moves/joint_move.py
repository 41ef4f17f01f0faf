"""``movej``: a move linear in joint space."""

from __future__ import annotations

from collections.abc import Sequence

from urwire.kinematics import RobotModel
from urwire.sim.moves.base import ZERO6, Vec
from urwire.sim.moves.path import PathLimits, PathMotion, Target
from urwire.sim.moves.profile import Profile
from urwire.sim.moves.vectors import EPS, check_limits, max_abs, scale, sub


class JointMove(PathMotion):
    """``movej``: linear in joint space, all joints arriving together, leading axis within a, v."""

    kind = "movej"

    def __init__(
        self, model: RobotModel, target: Target, limits: PathLimits, tcp: Sequence[float] = ZERO6
    ) -> None:
        super().__init__(model, limits, tcp)
        self.target = target
        self._delta: Vec = ZERO6

    def copy(self) -> JointMove:
        return JointMove(self.model, self.target, self.limits, self.tcp)

    def _plan(self, q0: Vec) -> None:
        target = self.target.q(self.model, q0, self.tcp)
        check_limits(self.model, target, self.kind)
        self.end_q = target
        self._delta = sub(target, q0)
        lead = max_abs(self._delta)
        if lead <= EPS:
            self.profile = Profile(0.0, 0.0, 0.0, 0.0, 0.0)
            return
        m = self.model
        speed_bound = min(
            m.max_joint_speed[i] / abs(d) for i, d in enumerate(self._delta) if abs(d) > EPS
        )
        acc_bound = min(
            m.max_joint_acceleration[i] / abs(d) for i, d in enumerate(self._delta) if abs(d) > EPS
        )
        self._profile(speed_bound, acc_bound, lead)

    def sample(self, t: float) -> tuple[Vec, Vec]:
        if t >= self.profile.duration:
            return self.end_q, ZERO6
        s, ds = self.profile.at(t)
        q = tuple(q0 + s * d for q0, d in zip(self.start_q, self._delta, strict=True))
        return q, scale(self._delta, ds)
