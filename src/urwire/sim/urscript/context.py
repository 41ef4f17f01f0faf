"""What URScript builtins work with: the robot, message output and a program's own state.

One :class:`ScriptContext` serves one running program. The interpreter passes it to every
builtin; whoever runs the program calls :meth:`ScriptContext.close` when the program ends or is
stopped, which removes its RTDE watchdogs, ends force, freedrive and teach mode and stops any
motion still executing and closes its sockets (as the controller does at program stop).
"""

from __future__ import annotations

import contextlib
import logging
import math
import random
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, Literal

from urwire.enums import RuntimeState
from urwire.kinematics import RobotModel
from urwire.sim.motion import JointStop, MotionController
from urwire.sim.robot import SimulatedRobot
from urwire.sim.urscript.script_sockets import ScriptSockets

__all__ = [
    "PROGRAM_STOP_DECELERATION",
    "ForceModeSettings",
    "MessageKind",
    "MessageSink",
    "ScriptContext",
    "ScriptMessage",
    "Watchdog",
    "WatchdogAction",
]

MessageKind = Literal["text", "popup", "warning", "error"]
WatchdogAction = Literal["ignore", "pause", "stop"]
PROGRAM_STOP_DECELERATION = 10.0  # rad/s^2 of the leading joint when a program stops


_logger = logging.getLogger("urwire.sim.script")


@dataclass(frozen=True)
class ScriptMessage:
    """What a program says: ``textmsg`` (kind "text") or ``popup`` (kind "popup", "warning",
    "error")."""

    text: str
    title: str | None = None
    kind: MessageKind = "text"
    blocking: bool = False


MessageSink = Callable[[ScriptMessage], None]


def discard_message(message: ScriptMessage) -> None:
    """The sink of a program no one listens to (any more)."""


@dataclass
class Watchdog:
    """``rtde_set_watchdog``: an RTDE input that must be updated at ``1 / period`` or faster."""

    variable: str
    period: float  # seconds
    action: WatchdogAction
    seen: int  # the input's update count at the last check
    last_update: float  # robot time of the last update (or of setting the watchdog)
    tripped: int = 0  # how often it fired


@dataclass
class ForceModeSettings:
    """The arguments of the last ``force_mode`` call."""

    task_frame: tuple[float, ...]
    selection_vector: tuple[int, ...]
    wrench: tuple[float, ...]
    type: int
    limits: tuple[float, ...]


@dataclass
class _ExternalSensor:
    enabled: bool = False
    mass: float = 0.0
    measuring_offset: tuple[float, ...] = (0.0, 0.0, 0.0)
    cog: tuple[float, ...] = (0.0, 0.0, 0.0)
    rtde_input: bool = False


@dataclass
class ScriptContext:
    """The robot a program drives, where its messages go, and what it has set up."""

    robot: SimulatedRobot
    message: MessageSink = discard_message
    seed: int = 0
    watchdogs: dict[str, Watchdog] = field(default_factory=dict)
    force_settings: ForceModeSettings | None = None
    force_damping: float = 0.005
    force_gain_scaling: float = 1.0
    freedrive_axes: tuple[int, ...] = (1, 1, 1, 1, 1, 1)
    freedrive_feature: tuple[float, ...] | str = (0.0,) * 6
    safety_transition_hardness: int = 0
    tcp_name: str = ""
    ft_sensor: _ExternalSensor = field(default_factory=_ExternalSensor)
    ft_zero: tuple[float, ...] = (0.0,) * 6  # the wrench zero_ftsensor() subtracted
    high_holding_torque: bool = True
    base_acceleration: tuple[float, ...] = (0.0, 0.0, 0.0)
    contact_since: int | None = None  # the step tool_contact() first saw the current contact
    closed: bool = False
    # The URScript thread running now (set by the interpreter) and the one that commanded the
    # motion in charge: two live threads cannot command motion at once.
    current_thread: Any = None
    motion_owner: Any = None
    motion_call_open: bool = False  # the owner is inside a motion command
    rng: random.Random = field(init=False)
    sockets: ScriptSockets = field(init=False)
    _listening: bool = field(default=False, init=False)
    _flushing: bool = field(default=False, init=False)

    def __post_init__(self) -> None:
        self.rng = random.Random(self.seed)
        self.sockets = ScriptSockets(allow_outbound=self.robot.config.allow_outbound)

    def watch_sockets(self) -> None:
        """Flush the program's sockets at every control step from now until it ends."""
        if not self._flushing:
            self.robot.listeners.append(self.sockets.flush_all)
            self._flushing = True

    # -- shortcuts -------------------------------------------------------------------------

    @property
    def motion(self) -> MotionController:
        """The arm's motion queue and executing motion (in step with the robot's positions)."""
        robot = self.robot
        robot.motion.sync(robot.q)
        return robot.motion

    @property
    def model(self) -> RobotModel:
        return self.robot.arm

    @property
    def tcp(self) -> tuple[float, ...]:
        return tuple(self.robot.tcp_offset)

    @property
    def period(self) -> float:
        return self.robot.period

    def steps(self, seconds: float) -> int:
        """Control steps that ``seconds`` take, at least one."""
        return max(1, math.ceil(seconds / self.robot.period - 1e-9))

    # -- watchdogs -------------------------------------------------------------------------

    def set_watchdog(self, variable: str, min_frequency: float, action: WatchdogAction) -> None:
        """Watch an RTDE input; a later call for the same input replaces the earlier one."""
        robot = self.robot
        self.watchdogs[variable] = Watchdog(
            variable,
            1.0 / min_frequency,
            action,
            robot.input_updates.get(variable, 0),
            robot.timestamp,
        )
        if not self._listening:
            robot.listeners.append(self._check_watchdogs)
            self._listening = True

    def _check_watchdogs(self, robot: SimulatedRobot) -> None:
        if robot.runtime_state != RuntimeState.PLAYING:
            return
        now = robot.timestamp
        for watchdog in self.watchdogs.values():
            count = robot.input_updates.get(watchdog.variable, 0)
            if count != watchdog.seen:
                watchdog.seen = count
                watchdog.last_update = now
                continue
            if now - watchdog.last_update <= watchdog.period + 1e-9:
                continue
            watchdog.last_update = now
            watchdog.tripped += 1
            if watchdog.action == "ignore":
                continue
            outcome = "paused" if watchdog.action == "pause" else "stopped"
            robot.events.emit(
                "watchdog",
                f"RTDE watchdog tripped: {watchdog.variable} not updated within "
                f"{watchdog.period:.6g} s; program {outcome}",
                logger=_logger,
                level=logging.WARNING,
                variable=watchdog.variable,
                action=watchdog.action,
            )
            self.message(
                ScriptMessage(
                    f"RTDE watchdog: {watchdog.variable} was not updated within "
                    f"{watchdog.period:.6g} s; program {outcome}",
                    kind="warning",
                )
            )
            if watchdog.action == "pause":
                robot.pause_program()
            else:
                robot.stop_program()
                return

    # -- program end -----------------------------------------------------------------------

    def close(self) -> None:
        """The program ended or was stopped: undo what only lives while it runs."""
        if self.closed:
            return
        self.closed = True
        robot = self.robot
        self.watchdogs.clear()
        self.sockets.close_all()
        if self._flushing:
            with contextlib.suppress(ValueError):
                robot.listeners.remove(self.sockets.flush_all)
            self._flushing = False
        if self._listening:
            with contextlib.suppress(ValueError):
                robot.listeners.remove(self._check_watchdogs)
            self._listening = False
        self.force_settings = robot.force_settings = None
        robot.force_mode = False
        robot.freedrive = False
        robot.teach_mode = False
        if robot.motion.busy and robot.can_move:
            robot.motion.replace(JointStop(robot.arm, PROGRAM_STOP_DECELERATION))
