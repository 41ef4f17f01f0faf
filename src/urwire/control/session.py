"""The control clients' procedures: connect, upload, recover, send and wait (sans-IO).

Like :mod:`urwire.rtde.session` serves both RTDE clients, :class:`ControlBase` holds what both
control clients share: the constructor and every multi-step exchange, written once as a
generator that yields requests (call a sub-client, take the next RTDE package, sleep, read the
clock) and is sent their results. :class:`~urwire.control.client.ControlClient` performs them
with threads and sockets, :class:`~urwire.control.aio.AsyncControlClient` with asyncio: only
that transport is written twice.
"""

from __future__ import annotations

import contextlib
from collections.abc import Callable, Generator
from dataclasses import dataclass, field
from typing import Any, Literal, TypeVar

from urwire import errors
from urwire.control import commands as specs
from urwire.control.commands import Spec
from urwire.control.core import (
    REASON_POLL,
    REASON_WAIT,
    ControlCore,
    ControlSettings,
    StallWatch,
    registers_in_use,
    remote_control_error,
)
from urwire.control.protocol import Command, Feedback, RegisterMap
from urwire.control.script import upload_text
from urwire.enums import SafetyMode
from urwire.procedure import Clock, Sleep
from urwire.rtde.recipe import InputRecipe
from urwire.version import ControllerVersion

__all__ = [
    "Call",
    "Clock",
    "ControlBase",
    "Listen",
    "NextPackage",
    "Open",
    "Pause",
    "Refresh",
    "Sleep",
]

T = TypeVar("T")
Target = Literal["rtde", "primary", "dashboard"]


@dataclass(frozen=True)
class Call:
    """Call ``method`` of the RTDE, primary or dashboard client (awaited by asyncio); its result."""

    target: Target
    method: str
    args: tuple[Any, ...] = ()
    kwargs: dict[str, Any] = field(default_factory=dict)


@dataclass(frozen=True)
class Open:
    """Connect the RTDE or primary client (the dashboard one connects on first use)."""

    target: Literal["rtde", "primary"]


@dataclass(frozen=True)
class NextPackage:
    """Take the next RTDE package into the core (and beat if quiet); at most ``timeout`` s."""

    timeout: float


@dataclass(frozen=True)
class Refresh:
    """Take what arrived before deciding: the RTDE packages, the newest being the state
    (``packages=False``: not them), and the robot messages (the blocking client looks at most
    every 20 ms, unless ``force``; asyncio's listener task takes them as they come). Asyncio's
    reader task takes packages only as its event loop reads them: a loop that was blocked has
    not yet read what queued up meanwhile, so this lets it read and takes all of it."""

    packages: bool = True
    force: bool = False


@dataclass(frozen=True)
class Listen:
    """Take the robot messages afresh from now on (for the script about to be sent); asyncio
    also starts its background reader of RTDE packages (the blocking client reads as it waits)."""


@dataclass(frozen=True)
class Pause:
    """Wait ``seconds`` while the RTDE stream keeps being read and the heartbeat sent."""

    seconds: float


Request = Call | Open | NextPackage | Refresh | Listen | Sleep | Pause | Clock
Procedure = Generator[Request, Any, T]
Condition = Callable[[float], bool]  # given the time


@dataclass(frozen=True)
class Watch:
    """What a wait raises on, besides its timeout, and how it looks.

    ``script``, ``robot``: a problem of the control script, of the robot (``during``: the
    command it interrupts); ``poll_first``: take the robot messages before each look at the
    condition (they decide it).
    """

    script: bool = True
    robot: bool = True
    during: str | None = None
    poll_first: bool = False


WATCH_ALL = Watch()


@dataclass(eq=False, repr=False)
class ControlOptions:
    """The arguments of a control client that it keeps as given (its public attributes)."""

    host: str
    timeout: float
    rtde_port: int
    primary_port: int
    dashboard_port: int | None
    upload: bool


class ControlBase(ControlOptions):
    """The constructor, settings and procedures of both control clients.

    ``registers``: ``"upper"`` (24-47, the default) or ``"lower"`` (0-23). ``upload``: send the
    control script on connect (False: adopt the one that runs). The robot must be powered on
    with brakes released (the client never does either).
    """

    def __init__(
        self,
        host: str,
        *,
        registers: Literal["upper", "lower"] = "upper",
        timeout: float = 5.0,
        stream_timeout: float = 0.1,
        idle_timeout: float = 1.0,
        watchdog_decel: float = 4.0,
        rtde_port: int = 30004,
        primary_port: int = 30001,
        dashboard_port: int | None = 29999,
        upload: bool = True,
        stop_script_on_close: bool = True,
    ) -> None:
        ControlOptions.__init__(
            self, host, timeout, rtde_port, primary_port, dashboard_port, upload
        )
        settings = ControlSettings.checked(
            registers, stream_timeout, idle_timeout, watchdog_decel, stop_script_on_close
        )
        self._core = ControlCore(settings)
        self._command_recipe: InputRecipe | None = None
        self._beat_recipe: InputRecipe | None = None
        self._slider_recipe: InputRecipe | None = None
        self._stream_recipe: InputRecipe | None = None
        self._last_send = 0.0
        self.frequency = 500.0
        self._init_transport()

    def _init_transport(self) -> None:
        """Set up the transport's own state; the base calls it at the end of ``__init__``."""

    @property
    def registers(self) -> RegisterMap:
        """The RTDE register range the control script uses."""
        return self._core.registers

    @property
    def controller_version(self) -> ControllerVersion:
        """The controller's software version (from RTDE)."""
        raise NotImplementedError

    # -- connecting ---------------------------------------------------------------------------

    def _connecting(self) -> Procedure[None]:
        """Check remote control, set up RTDE, connect the primary interface, start the script."""
        yield from self._checking_remote_control()
        yield from self._opening_rtde()
        yield Open("primary")
        yield NextPackage(self.timeout)
        error = self._core.robot_error(None)
        if error is not None:
            raise error
        if self.upload:
            yield from self._uploading()
        else:
            yield Listen()
            yield from self._waiting(
                lambda _: self._core.alive(),
                self.timeout,
                "the running control script",
                Watch(script=False),
            )
            self._core.adopt_script()

    def _checking_remote_control(self) -> Procedure[None]:
        if self.dashboard_port is None:
            return
        try:
            remote = yield Call("dashboard", "is_in_remote_control")
        except errors.VersionError:
            return  # CB3 and e-Series before 5.6 have no remote control mode
        if not remote:
            raise remote_control_error(self.host)

    def _opening_rtde(self) -> Procedure[None]:
        yield Open("rtde")
        registers = self._core.registers
        self.frequency = self.controller_version.max_frequency
        recipe = yield Call("rtde", "setup_outputs", (registers.outputs(), self.frequency))
        self._core.adopt_recipe(recipe, self.frequency)
        try:
            self._command_recipe = yield Call("rtde", "setup_inputs", (registers.command_inputs(),))
            self._beat_recipe = yield Call("rtde", "setup_inputs", ([registers.heartbeat],))
            self._stream_recipe = yield Call("rtde", "setup_inputs", (registers.stream_inputs(),))
        except errors.FieldInUseError as exc:
            raise registers_in_use(exc, registers) from exc
        yield Call("rtde", "start")

    def _uploading(self) -> Procedure[None]:
        """Send the control script and wait until it runs (a running one is replaced)."""
        yield Listen()
        core = self._core
        core.script_started()
        before = core.alive_before_upload()
        text = upload_text(core.script_settings(), self.controller_version)
        yield Call("primary", "send_script", (text,))
        yield from self._waiting(
            lambda _: core.script_running(before),
            self.timeout,
            "the control script to start",
            Watch(script=False, poll_first=True),
        )
        core.adopt_script()

    def _recovering(self, timeout: float) -> Procedure[None]:
        """Close the safety popup, unlock a protective stop (5 s after it), send the script."""
        deadline = (yield Clock()) + timeout
        yield Refresh()  # the newest state, not what queued up while nobody read
        with contextlib.suppress(errors.DashboardError):
            yield Call("dashboard", "close_safety_popup")
        package = self._core.package
        if package is not None and int(package.safety_mode) == SafetyMode.PROTECTIVE_STOP:
            while True:
                try:
                    yield Call(
                        "dashboard",
                        "unlock_protective_stop",
                        kwargs={"wait": True, "timeout": self.timeout},
                    )
                    break
                except errors.DashboardError:
                    if (yield Clock()) + 0.25 > deadline:
                        raise
                    yield Pause(0.25)
        yield from self._waiting(
            lambda _: self._core.robot_error(None) is None,
            max(0.1, deadline - (yield Clock())),
            "the robot to be ready to move",
            Watch(script=False, robot=False),
        )
        yield from self._uploading()

    # -- commands -----------------------------------------------------------------------------

    def _sending(self, spec: Spec) -> Procedure[int]:
        seq, values = self._core.encode(spec, self.controller_version)
        yield Call("rtde", "send", (self._command_recipe, values))
        self._last_send = yield Clock()
        return seq

    def _stopping_script(self) -> Procedure[None]:
        """End the control script on close, if it is still ours: by command, unacknowledged."""
        yield Refresh()
        if self._core.script_error() is None:
            yield from self._sending(specs.simple(Command.STOP_SCRIPT))

    def _prechecking(self, during: str | None = None) -> Procedure[None]:
        yield Refresh()
        core = self._core
        yield from self._raising_explained(core.watchdog_error() or core.problem(during), during)

    def _raising_explained(
        self, error: errors.Error | None, during: str | None = None
    ) -> Procedure[None]:
        if error is not None:
            explained = yield from self._explaining(error, during)
            if explained is not None:
                raise explained

    def _explaining(
        self, error: errors.Error, during: str | None = None
    ) -> Procedure[errors.Error | None]:
        """The script error with the controller's reason, if it arrives soon.

        The two interfaces do not keep each other's order: RTDE shows the program stopped before
        the primary interface's RUNTIME_EXCEPTION or KEY message arrives (it streams at 10 Hz),
        and a stop's KEY message can come before the RTDE package that shows the safety stop
        behind it. So wait a little for both: a robot problem that shows meanwhile is the
        reason. None: the problem went away (a KEY message that was only late).
        """
        core = self._core
        deadline = (yield Clock()) + REASON_WAIT
        current: errors.Error | None = error
        while core.needs_reason(current) and (yield Clock()) < deadline:
            with contextlib.suppress(errors.TimeoutError):  # no package for a moment: not
                yield NextPackage(REASON_POLL)  # what is being explained here
            robot = core.robot_error(during)
            if robot is not None:
                return robot
            yield Refresh(packages=False, force=True)
            current = core.script_error()
        return current

    def _acknowledging(self, spec: Spec, during: str | None) -> Procedure[tuple[int, Feedback]]:
        """Send a command and wait for its acknowledgement; raise if it was refused."""
        yield from self._prechecking()
        seq = yield from self._sending(spec)
        yield from self._waiting(
            lambda _: self._core.acknowledged(spec, seq),
            self.timeout,
            f"the control script to acknowledge {spec.name}",
            Watch(during=during),
        )
        return seq, self._core.accepted(spec, seq)

    def _finishing(self, spec: Spec, seq: int, timeout: float | None) -> Procedure[None]:
        """Wait until a motion has ended; ``timeout`` None: while it makes progress."""
        core = self._core
        stall = StallWatch(core, spec, seq, self.timeout, (yield Clock()))

        def finished(now: float) -> bool:
            if core.completed(spec, seq):
                return True
            if timeout is None:
                stall.check(now)
            return False

        limit = float("inf") if timeout is None else timeout
        yield from self._waiting(finished, limit, spec.name, Watch(during=spec.name))
        core.check_motion_end(spec, seq)

    def _waiting(
        self, condition: Condition, timeout: float, what: str, watch: Watch = WATCH_ALL
    ) -> Procedure[None]:
        """Take packages until ``condition(now)``; raise on a problem or after ``timeout``."""
        core = self._core
        deadline = (yield Clock()) + timeout
        during = watch.during
        while True:
            if watch.poll_first:
                yield Refresh(packages=False, force=True)
            if condition((yield Clock())):
                return
            if watch.robot:
                error = core.robot_error(during)
                if error is not None:
                    raise error
            if watch.script:
                yield Refresh(packages=False)
                yield from self._raising_explained(core.script_error(), during)
            remaining = deadline - (yield Clock())
            if remaining <= 0:
                raise errors.TimeoutError(f"waited {timeout:g} s for {what}")
            yield NextPackage(min(remaining, self.timeout))
