"""What the blocking and asyncio control clients share and that does no I/O.

:class:`ControlCore` reads each RTDE package into the robot's state and the script's
:class:`~urwire.control.protocol.Feedback`, notices problems (a safety stop, the script gone or
stalled, a watchdog expiry) and builds the errors a user sees. The clients feed it packages and
robot messages and wait; the procedures of :mod:`urwire.control.session` drive it. No clock
here either: the clients pass the time in.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

from urwire import errors
from urwire.control import commands as specs
from urwire.control.commands import Spec
from urwire.control.protocol import (
    FEEDBACK_FLOATS,
    FEEDBACK_INTS,
    STATE_FIELDS,
    CommandState,
    ControlSession,
    Feedback,
    RegisterMap,
    Status,
    positive,
    robot_problem,
    runtime_name,
)
from urwire.control.script import PROGRAM_NAME, ScriptSettings
from urwire.enums import RuntimeState
from urwire.primary.messages import ErrorCodeMessage, KeyMessage, RuntimeExceptionMessage
from urwire.primary.session import FATAL_REPORT_LEVELS, PROGRAM_STARTED, PROGRAM_STOPPED
from urwire.rtde.recipe import DataPackage, OutputRecipe
from urwire.version import ControllerVersion

__all__ = ["ControlCore", "ControlSettings", "StallWatch", "Tick"]

STALL_STEPS = 25  # control steps without the script's alive counter moving: it is not running
SLIDER_INPUTS = ("speed_slider_mask", "speed_slider_fraction")
REASON_WAIT = 0.3  # seconds to wait for the message that says why the script stopped
REASON_POLL = 0.01  # seconds between looks for it


@dataclass(frozen=True)
class ControlSettings:
    """How a control client talks to the script (the arguments of the clients)."""

    registers: RegisterMap
    stream_timeout: float = 0.1
    idle_timeout: float = 1.0
    watchdog_decel: float = 4.0
    stop_script_on_close: bool = True

    @classmethod
    def checked(
        cls,
        registers: str,
        stream_timeout: float,
        idle_timeout: float,
        watchdog_decel: float,
        stop_script_on_close: bool,
    ) -> ControlSettings:
        """The settings from a client's arguments; a clear error for a bad one."""
        return cls(
            RegisterMap.named(registers),
            stream_timeout=positive(stream_timeout, "stream_timeout"),
            idle_timeout=positive(idle_timeout, "idle_timeout"),
            watchdog_decel=positive(watchdog_decel, "watchdog_decel"),
            stop_script_on_close=stop_script_on_close,
        )


@dataclass(eq=False, slots=True)
class Tick:
    """One period of :meth:`ControlClient.cycles`: the fresh state and how the loop keeps up.

    ``state`` is the RTDE package that started the period (``state.actual_q``,
    ``state.timestamp``, ...). ``late`` is the number of controller packages missed before this
    period (0 when the loop keeps up); ``overruns`` counts the late periods so far.
    """

    index: int
    state: DataPackage = field(repr=False)
    late: int
    overruns: int

    @property
    def timestamp(self) -> float:
        return float(self.state.timestamp)

    @property
    def actual_q(self) -> tuple[float, ...]:
        return tuple(self.state.actual_q)

    @property
    def target_q(self) -> tuple[float, ...]:
        return tuple(self.state.target_q)

    @property
    def actual_tcp_pose(self) -> tuple[float, ...]:
        return tuple(self.state.actual_TCP_pose)


class ControlCore:
    """State and decisions of one control client (no sockets, no threads, no clock)."""

    def __init__(self, settings: ControlSettings) -> None:
        self.settings = settings
        self.registers = settings.registers
        self.session = ControlSession(settings.registers)
        self.period = 0.002
        self.package: DataPackage | None = None
        self.feedback: Feedback | None = None
        self._int_slot = 0
        self._float_slot = 0
        self._mode_slots: tuple[int, ...] = (0, 0, 0, 0)
        # From the newest package, read once per package (the checks run at 500 Hz).
        self.timestamp = 0.0
        self.robot_mode = 0
        self.safety_mode = 0
        self.runtime_state = 0
        self._alive_changed_at = 0.0
        self.checked: DataPackage | None = None  # the package problem() last found fine
        self.script_started()

    # -- setup ------------------------------------------------------------------------------

    def adopt_recipe(self, recipe: OutputRecipe, frequency: float) -> None:
        layout = recipe.layout
        first_int = self.registers.feedback_outputs()[0]
        first_float = self.registers.feedback_outputs()[FEEDBACK_INTS]
        self._int_slot = _slot(layout[first_int])
        self._float_slot = _slot(layout[first_float])
        self._mode_slots = tuple(
            _slot(layout[name])
            for name in ("timestamp", "robot_mode", "safety_mode", "runtime_state")
        )
        self.period = 1.0 / frequency

    def script_started(self) -> None:
        """A new script was sent: forget what the previous one said."""
        self._exception: RuntimeExceptionMessage | None = None
        self._replaced_by: str | None = None
        self._stopped = False
        self._fault: ErrorCodeMessage | None = None
        self._alive = -1
        self.started = False  # PROGRAM_XXX_STARTED of the script sent last has arrived

    # -- input ------------------------------------------------------------------------------

    def absorb(self, package: DataPackage) -> Feedback:
        values = package.values
        i, f = self._int_slot, self._float_slot
        feedback = Feedback.from_values(
            values[i : i + FEEDBACK_INTS], values[f : f + FEEDBACK_FLOATS]
        )
        self.package = package
        self.feedback = feedback
        self.session.latest = feedback
        t, r, sm, rs = self._mode_slots
        self.timestamp = float(values[t])
        self.robot_mode = values[r]
        self.safety_mode = values[sm]
        self.runtime_state = values[rs]
        if feedback.alive != self._alive:
            self._alive = feedback.alive
            self._alive_changed_at = self.timestamp
        return feedback

    def message(self, message: Any) -> None:
        """A robot message from the primary interface (KEY, RUNTIME_EXCEPTION, ERROR_CODE)."""
        if isinstance(message, RuntimeExceptionMessage):
            self._exception = message
        elif isinstance(message, KeyMessage):
            if message.title == PROGRAM_STOPPED and message.text == PROGRAM_NAME:
                self._stopped = True
            elif message.title == PROGRAM_STARTED and message.text == PROGRAM_NAME:
                # Ours (again): replacing the previous one sent its STOPPED just before this.
                self._stopped = False
                self._replaced_by = None
                self.started = True
            elif message.title == PROGRAM_STARTED:
                self._replaced_by = message.text
        elif isinstance(message, ErrorCodeMessage) and message.report_level in FATAL_REPORT_LEVELS:
            self._fault = message

    # -- decisions --------------------------------------------------------------------------

    def alive(self) -> bool:
        """Whether the script has run within the last few control steps (by the stream)."""
        package = self.package
        if package is None or self._alive < 0:
            return False
        return self.timestamp - self._alive_changed_at < STALL_STEPS * self.period + 1e-9

    def robot_error(self, during: str | None) -> errors.Error | None:
        """The error for a robot that cannot move now (``during``: the interrupted command)."""
        package = self.package
        if package is None:
            return None
        problem = robot_problem(self.robot_mode, self.safety_mode)
        if problem is None:
            return None
        if during is not None:
            return errors.MoveInterruptedError(
                f"{during} was interrupted: {problem}; call recover() once the cause is cleared",
                self.safety_mode,
                self.robot_mode,
            )
        return errors.RobotNotReadyError(
            f"the robot cannot move: {problem}. Power it on and release the brakes "
            "(robot.power_on(); robot.brake_release()), or call recover() after a stop",
            self.robot_mode,
            self.safety_mode,
        )

    def script_error(self) -> errors.ControlScriptError | None:
        """The error if the control script is not running, else None."""
        exception = self._exception
        if exception is not None:
            return errors.ControlScriptError(
                f"the control script failed at line {exception.line}, column {exception.column}: "
                f"{exception.text}",
                exception.text,
                exception.line,
                exception.column,
            )
        if self._replaced_by is not None:
            return errors.ControlScriptError(
                f"the control script was replaced by the program {self._replaced_by!r}; "
                "call reupload() to take control again"
            )
        if self._fault is not None:
            return errors.ControlScriptError(
                f"the controller reported C{self._fault.code}: {self._fault.text}"
            )
        package = self.package
        if package is None:
            return None
        state = self.runtime_state
        if state in (RuntimeState.PAUSED, RuntimeState.PAUSING):
            return None  # a safety stop pauses it; robot_error() says why
        if self._stopped or state != RuntimeState.PLAYING:
            return errors.ControlScriptError(
                f"the control script is not running (program state {runtime_name(state)}); "
                "call reupload() to start it again"
            )
        if not self.alive():
            return errors.ControlScriptError(
                "the control script stopped responding (another program may have replaced it); "
                "call reupload() to start it again"
            )
        return None

    def needs_reason(self, error: errors.Error | None) -> bool:
        """True for a script error that a robot message still on its way may explain."""
        return (
            isinstance(error, errors.ControlScriptError)
            and error.text is None
            and self._replaced_by is None
        )

    def watchdog_error(self) -> errors.WatchdogError | None:
        feedback = self.feedback
        if feedback is None or not self.session.new_watchdog_trip(feedback):
            return None
        return errors.WatchdogError(
            "the control script's watchdog stopped the arm: the client sent nothing for longer "
            f"than {self.settings.stream_timeout:g} s while streaming or "
            f"{self.settings.idle_timeout:g} s otherwise"
        )

    def problem(self, during: str | None = None) -> errors.Error | None:
        """The first problem to report now, or None."""
        error = self.robot_error(during) or self.script_error()
        self.checked = self.package if error is None else None
        return error

    def refusal(self, spec: Spec, seq: int) -> errors.Error:
        feedback = self.feedback
        status = None if feedback is None else self.session.status_of(seq, feedback)
        if status is Status.UNREACHABLE:
            return errors.UnreachableError(
                f"{spec.name}: the controller found no inverse kinematics solution for "
                f"{_show(spec.target)}",
                spec.target,
            )
        if status is Status.WATCHDOG:
            return errors.WatchdogError(f"{spec.name} was stopped by the script's watchdog")
        if status is Status.UNKNOWN_COMMAND:
            return errors.ControlScriptError(
                f"the control script does not know {spec.name}: reupload() the script"
            )
        return errors.InvalidValueError(f"the control script refused the arguments of {spec.name}")

    def state_of(self, spec: Spec, seq: int) -> CommandState:
        feedback = self.feedback
        if feedback is None:
            return CommandState.SENT
        return self.session.state_of(seq, feedback, spec.motion)

    def motion_status(self, seq: int) -> Status | None:
        feedback = self.feedback
        return None if feedback is None else self.session.status_of(seq, feedback)

    def progress(self, seq: int) -> float:
        feedback = self.feedback
        if feedback is None:
            return 0.0
        if feedback.motion == seq:
            return 1.0 if feedback.motion_status != Status.RUNNING else feedback.progress
        return 1.0 if feedback.motion and feedback.motion != seq else 0.0

    def script_settings(self) -> ScriptSettings:
        """What the control script is sent with (registers, watchdog limits)."""
        return ScriptSettings(
            base=self.registers.base,
            stream_limit=self.stream_steps,
            idle_limit=self.idle_steps,
            watchdog_decel=self.settings.watchdog_decel,
        )

    def alive_before_upload(self) -> int | None:
        """The script's alive counter now: a new script shows it has started by changing it."""
        return self.feedback.alive if self.feedback is not None else None

    def script_running(self, before: int | None) -> bool:
        """Whether the script sent last runs and has answered; raises its failure if it says why."""
        error = self.script_error()
        if error is not None and error.text is not None:
            raise error
        feedback = self.feedback
        return (
            feedback is not None
            and self.package is not None
            and int(self.package.runtime_state) == RuntimeState.PLAYING
            and self.alive()
            and (before is None or feedback.alive != before)
            and feedback.accepted == feedback.completed
            and self.started
        )

    def adopt_script(self) -> None:
        """The script runs: count commands from what it has done so far."""
        feedback = self.feedback
        assert feedback is not None
        self.session.reset(feedback)

    def encode(self, spec: Spec, version: ControllerVersion) -> tuple[int, dict[str, Any]]:
        """The sequence number and the register values that send ``spec``."""
        spec.check_version(version)
        return self.session.encode(spec.command, spec.ints, spec.floats)

    def acknowledged(self, spec: Spec, seq: int) -> bool:
        return self.state_of(spec, seq) is not CommandState.SENT

    def accepted(self, spec: Spec, seq: int) -> Feedback:
        """The feedback of an acknowledged command; raises the refusal if it was refused."""
        if self.state_of(spec, seq) is CommandState.REFUSED:
            raise self.refusal(spec, seq)
        feedback = self.feedback
        assert feedback is not None
        return feedback

    def completed(self, spec: Spec, seq: int) -> bool:
        return self.state_of(spec, seq) is CommandState.COMPLETED

    def check_motion_end(self, spec: Spec, seq: int) -> None:
        """After a motion ended: raise if the script's watchdog ended it."""
        if self.motion_status(seq) is Status.WATCHDOG:
            self.watchdog_error()  # reported here, not again at the next call
            raise errors.WatchdogError(
                f"{spec.name} was stopped by the control script's watchdog: the client was "
                "quiet for too long"
            )

    def stream_error(self, during: str) -> errors.Error | None:
        """The problem to raise before streaming, unless the newest package was checked."""
        if self.checked is not None and self.checked is self.package:  # cycles() checked it
            return None
        return self.watchdog_error() or self.problem(during)

    def watchdog_spec(self, stream_timeout: float, idle_timeout: float, frequency: float) -> Spec:
        """The command that changes the script's watchdog (limits in seconds)."""
        stream = round(positive(stream_timeout, "stream_timeout") * frequency)
        idle = round(positive(idle_timeout, "idle_timeout") * frequency)
        return specs.watchdog(stream, idle)

    def adopt_watchdog(self, stream_timeout: float, idle_timeout: float) -> None:
        """The script took the new watchdog limits."""
        settings = self.settings
        self.settings = ControlSettings(
            self.registers,
            float(stream_timeout),
            float(idle_timeout),
            settings.watchdog_decel,
            settings.stop_script_on_close,
        )

    @property
    def beat_interval(self) -> float:
        """How often a quiet client sends a heartbeat."""
        return min(0.05, self.settings.idle_timeout / 5)

    @property
    def stream_steps(self) -> int:
        return max(1, round(self.settings.stream_timeout / self.period))

    @property
    def idle_steps(self) -> int:
        return max(1, round(self.settings.idle_timeout / self.period))


@dataclass(eq=False)
class StallWatch:
    """Notices a motion that makes no progress (the speed slider at 0, say) for ``limit`` s.

    Progress is the script's path fraction plus the joints' speeds: either moving counts.
    ``since``: when it was last seen to move (at first: when the watch started).
    """

    core: ControlCore
    spec: Spec
    seq: int
    limit: float
    since: float
    _marker: float = field(default=-1.0, init=False)

    def check(self, now: float) -> None:
        """Raise :class:`~urwire.errors.TimeoutError` if nothing moved for ``limit`` s."""
        package = self.core.package
        if package is None:
            return
        marker = self.core.progress(self.seq) + sum(abs(v) for v in package.actual_qd)
        if marker != self._marker:
            self._marker, self.since = marker, now
        elif now - self.since > self.limit:
            raise errors.TimeoutError(
                f"{self.spec.name} made no progress for {self.limit:g} s "
                "(is the speed slider at 0?)"
            )


class CyclePacer:
    """The bookkeeping of ``cycles(frequency)`` shared by both clients: which package starts a
    period, and how many periods the loop body missed."""

    def __init__(self, controller_frequency: float, frequency: float) -> None:
        self.period = packages_per_cycle(controller_frequency, frequency) / controller_frequency
        # A loop body this long [s] may have let the next package queue up: the next tick is
        # then the newest package, taken with everything that arrived (not one by one).
        self.backlog_after = 0.8 / controller_frequency
        self.index = 0
        self.overruns = 0
        self.last: float | None = None

    def due(self, package: DataPackage) -> bool:
        """True if ``package`` starts the next period (the first package always does)."""
        return self.last is None or float(package.timestamp) - self.last >= self.period - 1e-9

    def tick(self, package: DataPackage) -> Tick:
        """The :class:`Tick` for ``package``, which :meth:`due` accepted."""
        now = float(package.timestamp)
        late = 0 if self.last is None else max(0, round((now - self.last) / self.period) - 1)
        if late:
            self.overruns += 1
        self.last = now
        tick = Tick(self.index, package, late, self.overruns)
        self.index += 1
        return tick


def packages_per_cycle(controller_frequency: float, frequency: float) -> int:
    """How many controller packages make one period of ``cycles(frequency)``, checked.

    The loop is paced on the controller's packages, so its frequency must be the controller's
    own or a whole fraction of it (500, 250, 125, 100 ... on e-Series; 125 on CB3).
    """
    wanted = positive(frequency, "frequency")
    every = round(controller_frequency / wanted)
    if every < 1 or abs(controller_frequency / every - wanted) > 1e-6 * wanted:
        if wanted > controller_frequency:
            problem = f"this controller streams at most {controller_frequency:g} Hz"
        else:
            problem = f"it is not a whole fraction of the controller's {controller_frequency:g} Hz"
        choices = ", ".join(f"{controller_frequency / n:g}" for n in (1, 2, 4, 5))
        raise errors.InvalidValueError(
            f"cycles({frequency:g} Hz): {problem}; the loop is paced on its packages "
            f"(use {choices} Hz, ...)"
        )
    return every


def slider_fraction(fraction: float) -> float:
    """The speed slider fraction, checked (0..1)."""
    value = float(fraction)
    if not 0.0 <= value <= 1.0:
        raise errors.InvalidValueError(f"the speed slider is 0..1, not {fraction}")
    return value


def remote_control_error(host: str) -> errors.NotInRemoteControlError:
    return errors.NotInRemoteControlError(
        f"the robot at {host} is in local control: switch it to remote control "
        "on the teach pendant to move it from the network"
    )


def registers_in_use(
    exc: errors.FieldInUseError, registers: RegisterMap
) -> errors.ControlRegistersInUseError:
    """The error for input registers another RTDE client holds."""
    return errors.ControlRegistersInUseError(
        exc.fields,
        hint=(
            f"the control script needs registers {registers.range_text}; "
            f'use registers="{registers.other}" to take the other range'
        ),
    )


def not_connected() -> errors.NotConnectedError:
    return errors.NotConnectedError("the control client is not connected")


def _slot(slot: int | tuple[int, int]) -> int:
    return slot if isinstance(slot, int) else slot[0]


def _show(values: Sequence[float]) -> str:
    return "[" + ", ".join(f"{v:.4f}" for v in values) + "]"


def state_fields() -> tuple[str, ...]:
    return STATE_FIELDS
