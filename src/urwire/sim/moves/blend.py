"""What remains of a motion that was taken over: offsets that fade to zero under its successor."""

from __future__ import annotations

from urwire.kinematics import RobotModel
from urwire.sim.moves.base import ZERO6, Vec
from urwire.sim.moves.path import PathMotion
from urwire.sim.moves.stop import stop_time
from urwire.sim.moves.vectors import scale, sub


class PathRemainder:
    """The rest of a path motion after it handed over: its offset from its own target."""

    def __init__(self, motion: PathMotion) -> None:
        self.motion = motion

    @property
    def done(self) -> bool:
        return self.motion.finished

    def advance(self, dt: float) -> tuple[Vec, Vec]:
        q, qd = self.motion.advance(dt)
        return sub(q, self.motion.end_q), qd


class StopRemainder:
    """A linear stop of velocities ``qd0`` as an offset from where the stop ends."""

    def __init__(self, qd0: Vec, duration: float) -> None:
        self.qd0 = qd0
        self.duration = duration
        self.elapsed = 0.0

    @classmethod
    def of(cls, model: RobotModel, qd: Vec, a: float) -> tuple[StopRemainder, Vec]:
        """The remainder and the displacement from here to where the stop ends."""
        duration = stop_time(model, qd, a)
        return cls(qd, duration), scale(qd, 0.5 * duration)

    @property
    def done(self) -> bool:
        return self.elapsed >= self.duration

    def advance(self, dt: float) -> tuple[Vec, Vec]:
        self.elapsed = min(self.elapsed + dt, self.duration)
        rest = self.duration - self.elapsed
        if self.duration <= 0.0 or rest <= 0.0:
            return ZERO6, ZERO6
        k = rest / self.duration
        return scale(self.qd0, -0.5 * rest * k), scale(self.qd0, k)


Remainder = PathRemainder | StopRemainder
