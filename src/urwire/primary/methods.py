"""The primary clients' commands and waits, declared once for the blocking and asyncio client.

Each is a procedure of the requests below; :class:`~urwire.primary.client.PrimaryClient`
performs them with its reader thread and condition, :class:`~urwire.primary.aio.AsyncPrimaryClient`
with asyncio (see :mod:`urwire.twin`).
"""

from __future__ import annotations

import time
from collections.abc import Callable, Generator
from dataclasses import dataclass
from typing import Any, TypeVar

from urwire.primary.messages import RobotMessage
from urwire.primary.robot_state import RobotState
from urwire.primary.session import (
    BRAKE_RELEASE,
    POWER_OFF,
    POWER_ON,
    STOP_PROGRAM,
    UNLOCK_PROTECTIVE_STOP,
    PrimaryBase,
    ProgramWatch,
    Subscription,
    deadline_after,
    prepare_program,
    script_bytes,
)
from urwire.procedure import Clock
from urwire.twin import Preset, procedure

__all__ = ["Locked", "PrimaryMethods", "Send", "Until", "next_message"]

T = TypeVar("T")


@dataclass(frozen=True)
class Send:
    """Send ``data`` (``what`` names it in errors)."""

    data: bytes
    what: str


@dataclass(frozen=True)
class Locked:
    """Call ``action`` on the session's state (the blocking client holds its lock); its result."""

    action: Callable[[], Any]


@dataclass(frozen=True)
class Until:
    """Wait until ``found()`` is not None (checked after every change); that is the result.

    Raises :class:`urwire.TimeoutError` naming ``what()`` once ``deadline`` passes.
    """

    found: Callable[[], Any]
    deadline: float
    budget: float
    what: Callable[[], str]


Procedure = Generator[Send | Locked | Until | Clock, Any, T]


def next_message(sub: Subscription[T], end: type[Exception]) -> T | None:
    """A message iterator's next message, None while none has come; raises ``end`` once the
    subscription has ended and its queue is drained."""
    message = sub.poll()
    if message is None and sub.finished:
        raise end
    return message


class PrimaryMethods(PrimaryBase):
    """What both primary clients do beyond connecting and streaming messages."""

    def _waiting_for(
        self, condition: Callable[[], bool], wait: float, what: str
    ) -> Procedure[None]:
        """Until ``condition()`` (the connection checked each time), at most ``wait`` s."""
        deadline = deadline_after(wait, (yield Clock()))

        def found() -> bool | None:
            self._session.check()
            return True if condition() else None

        yield Until(found, deadline, wait, lambda: what)

    def _perform(self, request: Send | Locked | Until | Clock) -> Any:
        """Do a request by the client's transport (asyncio: maybe an awaitable of the result)."""
        if isinstance(request, Send):
            return self._send(request.data, request.what)
        if isinstance(request, Clock):
            return time.monotonic()
        if isinstance(request, Locked):
            return self._locked(request.action)
        return self._until(request)

    def _send(self, data: bytes, what: str) -> Any:
        raise NotImplementedError

    def _locked(self, action: Callable[[], T]) -> T:
        return action()

    def _until(self, request: Until) -> Any:
        raise NotImplementedError

    def _checked_state(self) -> RobotState | None:
        self._session.check()
        return self._session.latest_state

    @procedure
    def state(self, timeout: float | None = None) -> Procedure[RobotState]:
        """The newest robot state; waits (at most ``timeout``) for the first one."""
        wait = self.timeout if timeout is None else timeout
        deadline = deadline_after(wait, (yield Clock()))
        state: RobotState = yield Until(
            self._checked_state, deadline, wait, lambda: "a robot state"
        )
        return state

    @procedure
    def wait_for_state(
        self, predicate: Callable[[RobotState], bool], timeout: float | None = None
    ) -> Procedure[RobotState]:
        """The first robot state, from the newest one on, for which ``predicate`` is true."""
        wait = self.timeout if timeout is None else timeout
        deadline = deadline_after(wait, (yield Clock()))
        session = self._session
        sub = yield Locked(lambda: session.subscribe((RobotState,)))
        try:
            current = session.latest_state
            if current is not None and predicate(current):
                return current
            what = "a robot state satisfying the condition"
            state: RobotState = yield Until(
                lambda: self._matching_state(sub, predicate), deadline, wait, lambda: what
            )
            return state
        finally:
            yield Locked(lambda: session.unsubscribe(sub))

    @procedure
    def send_script(self, text: str) -> Procedure[None]:
        """Send URScript as it is, with a newline added if missing.

        A ``def name(): ... end`` program replaces the running program; a ``sec name(): ...
        end`` program runs beside it with no feedback; a single line (a statement or a
        controller command such as ``power on``) is sent as it is, not wrapped into a program
        (see :func:`~urwire.primary.session.wrap_program` for that).
        """
        yield Send(script_bytes(text), "URScript")

    @procedure
    def run_script(
        self, text: str, timeout: float | None = None, *, name: str | None = None
    ) -> Procedure[None]:
        """Run a program and return once it has stopped.

        ``text`` is a ``def name(): ... end`` program, or statements, which are wrapped into
        ``def <name>():`` (``urwire_<n>`` if no ``name`` is given). Waits for the KEY messages
        ``PROGRAM_XXX_STARTED`` and then ``PROGRAM_XXX_STOPPED`` with the program's name; raises
        :class:`~urwire.primary.session.ProgramError` (a :class:`~urwire.errors.ScriptError`
        with ``line``/``column``/``text``) on a RUNTIME_EXCEPTION, an ERROR_CODE of level FAULT
        or worse, or C210 (read-only interface), and :class:`urwire.TimeoutError` naming the
        message it still waited for after ``timeout`` seconds.
        """
        program_name, program = prepare_program(text, name)
        wait = self.timeout if timeout is None else timeout
        deadline = deadline_after(wait, (yield Clock()))
        watch = ProgramWatch(program_name)
        session = self._session
        sub = yield Locked(lambda: session.subscribe((RobotMessage,)))
        try:
            yield Send(script_bytes(program), f"program {program_name!r}")
            done = lambda: True if self._program_done(sub, watch) else None  # noqa: E731
            yield Until(done, deadline, wait, lambda: watch.waiting_for)
        finally:
            yield Locked(lambda: session.unsubscribe(sub))

    def _sending(self, line: str) -> Procedure[None]:
        yield Send(script_bytes(line), line)

    # Controller commands: one line each, sent as it is.
    power_on = Preset(
        _sending, POWER_ON, "Send ``power on`` (the robot goes to POWER_ON, then IDLE)."
    )
    power_off = Preset(_sending, POWER_OFF, "Send ``power off``.")
    brake_release = Preset(
        _sending, BRAKE_RELEASE, "Send ``set robotmode run`` (release the brakes: IDLE to RUNNING)."
    )
    unlock_protective_stop = Preset(
        _sending, UNLOCK_PROTECTIVE_STOP, "Send ``set unlock protective stop``."
    )
    stop_program = Preset(_sending, STOP_PROGRAM, "Send ``stop program``.")
