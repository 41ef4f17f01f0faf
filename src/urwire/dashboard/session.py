"""What a dashboard client decides, shared by the blocking and asyncio clients (sans-IO).

The transports only open and close connections, move bytes, sleep and read their clock.
:class:`DashboardSession` holds the rest: the settings, the :class:`~urwire.dashboard.tracker.
ReplyTracker`, the controller version that gates commands, and the policy, written once as
*procedures*: generators that yield a request (:class:`Open`, :class:`Close`, :class:`Drain`,
:class:`Exchange`, and the shared :class:`~urwire.procedure.Sleep` (which the clients perform
without holding their lock) and :class:`~urwire.procedure.Clock`) and are sent its result, as the
RTDE session does (:mod:`urwire.rtde.session`).

Reply matching: before a command is sent, everything the connection has already received is fed
to the tracker (:class:`Drain`) and attributed to earlier commands or dropped as stray, so a stray
line can never become the answer to the next command. A command that timed out stays queued; its
late reply is dropped when it arrives. If two replies are overdue at once the connection is out of
step and is re-opened before the next command.

Reconnecting: if the server closed the connection while idle, the next command re-connects first
(nothing was sent, so this is safe for every command). If the connection breaks after a command was
sent, a query is retried once on a new connection; a state-changing command raises
:class:`~urwire.errors.ConnectionLostError`, since it may or may not have been executed.

Waiting: ``wait=True`` polls the state a command leads to every :data:`~urwire.dashboard.commands.
POLL_INTERVAL` seconds until it is reached, within the caller's ``timeout`` (default
:data:`~urwire.dashboard.commands.DEFAULT_WAIT_TIMEOUT`), which bounds the reply and the wait
together.
"""

from __future__ import annotations

import contextlib
from collections import deque
from collections.abc import Generator
from dataclasses import dataclass
from typing import Any, TypeVar

from urwire import errors
from urwire.client_base import ClientBase
from urwire.dashboard import commands as cmd
from urwire.dashboard.tracker import DiscardedLine, PendingReply, ReplyTracker
from urwire.forwarding import Forwarded
from urwire.procedure import Clock, Run, Sleep
from urwire.version import ControllerVersion

__all__ = [
    "DEFAULT_TIMEOUT",
    "TIMED_OUT",
    "Clock",
    "Close",
    "DashboardBase",
    "DashboardSession",
    "Drain",
    "Dropped",
    "Exchange",
    "Open",
    "Procedure",
    "Request",
    "Run",
    "Sleep",
]

T = TypeVar("T")

DEFAULT_TIMEOUT = 5.0


# -- what a procedure asks of its transport --------------------------------------------------------


@dataclass(frozen=True, slots=True)
class Open:
    """Open a new connection (none is open); the result is None, a failure raises."""


@dataclass(frozen=True, slots=True)
class Close:
    """Close the connection if one is open and call :meth:`DashboardSession.connection_closed`."""


@dataclass(frozen=True, slots=True)
class Drain:
    """Feed everything already received to :meth:`DashboardSession.receive_data`.

    The result is True if the connection is open and usable, False if there is none, the server
    closed it, it broke, or it sent a line over the length limit.
    """


@dataclass(frozen=True, slots=True)
class Exchange:
    """Send ``data`` (nothing if empty), then wait up to ``timeout`` s for ``pending``'s reply.

    The transport feeds what it receives to :meth:`DashboardSession.receive_data` until
    ``pending.reply`` is set. The result is the reply text, :data:`TIMED_OUT`, or a
    :class:`Dropped` saying why the connection ended.
    """

    data: bytes
    pending: PendingReply
    timeout: float


Request = Open | Close | Drain | Exchange | Sleep | Clock

Procedure = Generator[Request, Any, T]
"""A generator yielding requests; the transport sends each its result; its return is the result."""


@dataclass(frozen=True, slots=True)
class Dropped:
    """The connection ended during an :class:`Exchange`: closed, broken, or sent invalid data."""

    reason: str
    error: errors.Error | None = None
    """The error to raise as it is (e.g. a line over the length limit), if any."""


class _TimedOut:
    def __repr__(self) -> str:
        return "TIMED_OUT"


TIMED_OUT = _TimedOut()
"""The result of an :class:`Exchange` whose reply did not come within its timeout."""


class _Lost(Exception):
    """Internal: the connection ended while a reply was awaited (always converted)."""


class DashboardSession:
    """One dashboard client's state and policy; the transport performs what its procedures ask."""

    def __init__(
        self,
        host: str,
        port: int,
        *,
        timeout: float = DEFAULT_TIMEOUT,
        max_line_length: int = cmd.DEFAULT_MAX_LINE_LENGTH,
    ) -> None:
        if timeout <= 0:
            raise errors.InvalidValueError(f"timeout must be positive, not {timeout}")
        self.host = host
        self.port = port
        self.timeout = timeout
        self.tracker = ReplyTracker(max_line_length)
        self.version_info: cmd.PolyscopeVersion | None = None
        self.closed = True

    @property
    def where(self) -> str:
        return f"the dashboard server at {self.host}:{self.port}"

    @property
    def controller_version(self) -> ControllerVersion | None:
        return None if self.version_info is None else self.version_info.version

    @property
    def discarded(self) -> deque[DiscardedLine]:
        return self.tracker.discarded

    # -- for the transports ------------------------------------------------------------------------

    def receive_data(self, data: bytes) -> list[PendingReply]:
        """Feed received bytes; the waiting commands they answer (RemoteProtocolError: unusable)."""
        return self.tracker.receive_data(data)

    def connection_closed(self) -> None:
        """The transport closed or lost its connection: nothing pending on it will be answered."""
        self.tracker.reset()

    # -- procedures --------------------------------------------------------------------------------

    def connect(self) -> Procedure[None]:
        """Connect, check the greeting and read the controller version (``PolyscopeVersion``)."""
        self.closed = False
        try:
            yield from self._open()
        except BaseException:
            self.closed = True
            raise

    def call(
        self,
        command: cmd.DashboardCommand[T],
        argument: str | None = None,
        *,
        wait: bool = False,
        timeout: float | None = None,
    ) -> Procedure[T]:
        """Send one table command, interpret its reply and, with ``wait``, wait for its state."""
        line = self._prepare(command, argument)
        started = yield Clock()
        reply = yield from self._request(command, line, self._reply_timeout(command, timeout))
        result = command.interpret(reply, line)
        if command is cmd.QUIT:
            yield from self.close()
        if wait:
            condition = command.wait_condition(argument)
            if condition is not None:
                yield from self._wait_until(condition, line, started, self._wait_budget(timeout))
        return result

    def execute(
        self, line: str, *, wait: bool = False, timeout: float | None = None
    ) -> Procedure[Any]:
        """:meth:`call` for a command given as text (``"power on"``, ``"load x.urp"``)."""
        parsed = cmd.parse_command_line(line.strip())
        if parsed is None:
            raise errors.InvalidValueError(
                f"{line!r} is not a dashboard command; known: "
                + ", ".join(sorted(c.usage for c in cmd.COMMANDS))
            )
        return (yield from self.call(parsed.command, parsed.argument, wait=wait, timeout=timeout))

    def send(self, line: str, *, timeout: float | None = None) -> Procedure[str]:
        """Send one raw command line; the reply line as received (no interpretation)."""
        cmd.encode_line(line)  # one line of valid text, checked before anything is sent
        parsed = cmd.parse_command_line(line)
        entry = parsed.command if parsed is not None else None
        self._require_open()
        reply = yield from self._request(entry, line, self._reply_timeout(entry, timeout))
        if entry is cmd.QUIT:
            yield from self.close()
        return reply

    def close(self) -> Procedure[None]:
        """Close the connection; no automatic reconnect afterwards."""
        self.closed = True
        yield Close()

    # -- the steps ---------------------------------------------------------------------------------

    def _open(self) -> Procedure[None]:
        yield Close()
        # Queue the greeting first: a transport may receive it before the open completes.
        greeting = self.tracker.expect_greeting()
        yield Open()
        try:
            outcome = yield Exchange(b"", greeting, self.timeout)
            text = yield from self._reply(greeting, outcome, "the greeting", self.timeout)
            self._check_greeting(text)
            version = cmd.POLYSCOPE_VERSION
            reply = yield from self._exchange(version, version.text, self.timeout)
        except _Lost as exc:
            yield Close()
            raise errors.ConnectionLostError(
                f"{self.where} closed the connection during the greeting: {exc}"
            ) from None
        except Exception:
            yield Close()
            raise
        self.version_info = None
        self._after_reply(cmd.POLYSCOPE_VERSION, reply)

    def _request(
        self, command: cmd.DashboardCommand[Any] | None, line: str, timeout: float
    ) -> Procedure[str]:
        for attempt in range(2):
            self._require_open()
            usable = yield Drain()
            if not usable:  # nothing was sent yet, so reconnecting is safe for any command
                yield from self._open()
            try:
                reply = yield from self._exchange(command, line, timeout)
            except _Lost as exc:
                yield Close()
                if attempt == 0 and command is not None and command.idempotent:
                    continue
                raise self._lost_error(line, command, str(exc)) from None
            self._after_reply(command, reply)
            return reply
        raise AssertionError("unreachable")  # pragma: no cover

    def _exchange(
        self, command: cmd.DashboardCommand[Any] | None, line: str, timeout: float
    ) -> Procedure[str]:
        data = cmd.encode_line(line)
        pending = self.tracker.sent(command, line)
        outcome = yield Exchange(data, pending, timeout)
        return (yield from self._reply(pending, outcome, line, timeout))

    def _reply(
        self, pending: PendingReply, outcome: object, what: str, timeout: float
    ) -> Procedure[str]:
        if isinstance(outcome, str):
            return outcome
        if isinstance(outcome, Dropped):
            if outcome.error is not None:
                yield Close()
                raise outcome.error
            raise _Lost(outcome.reason)
        if outcome is not TIMED_OUT:  # pragma: no cover - the transports give only these
            raise AssertionError(f"unexpected exchange result {outcome!r}")
        self.tracker.abandon(pending)  # its reply is dropped when it arrives
        if pending.greeting or self.tracker.abandoned > 1:
            yield Close()  # out of step: start afresh on the next command
        raise errors.TimeoutError(f"no reply to {what!r} from {self.where} within {timeout} s")

    def _wait_until(
        self, condition: cmd.WaitCondition[Any], line: str, started: float, budget: float
    ) -> Procedure[None]:
        while True:
            value = yield from self.call(condition.query)
            if condition.accept(value):
                return
            now = yield Clock()
            remaining = started + budget - now
            if remaining <= 0:
                raise errors.TimeoutError(
                    f"after {line!r}: {condition.description} not reached within {budget} s "
                    f"(last {condition.query.text}: {_show(value)})"
                )
            yield Sleep(min(cmd.POLL_INTERVAL, remaining))

    # -- checks and bookkeeping (no I/O) -----------------------------------------------------------

    def _require_open(self) -> None:
        if self.closed:
            raise errors.NotConnectedError(f"not connected to {self.where}: call connect() first")

    def _prepare(self, command: cmd.DashboardCommand[Any], argument: str | None) -> str:
        """Build the command line and check the controller has the command, before any I/O."""
        line = command.build_line(argument)
        self._require_open()
        version = self.controller_version
        if version is not None:
            command.check_available(version)
        return line

    def _reply_timeout(
        self, command: cmd.DashboardCommand[Any] | None, timeout: float | None
    ) -> float:
        if timeout is not None:
            if timeout <= 0:
                raise errors.InvalidValueError(f"timeout must be positive, not {timeout}")
            return timeout
        if command is None or command.timeout_class is cmd.TimeoutClass.QUERY:
            return self.timeout
        return max(self.timeout, float(command.timeout_class.value))

    @staticmethod
    def _wait_budget(timeout: float | None) -> float:
        return cmd.DEFAULT_WAIT_TIMEOUT if timeout is None else timeout

    def _check_greeting(self, line: str) -> None:
        if not line.startswith(cmd.GREETING):
            raise errors.RemoteProtocolError(
                f"{self.where} is not a dashboard server: it greeted with {line!r}, "
                f"expected {cmd.GREETING!r}"
            )

    def _lost_error(
        self, line: str, command: cmd.DashboardCommand[Any] | None, reason: str
    ) -> errors.ConnectionLostError:
        message = f"connection to {self.where} lost while waiting for the reply to {line!r}"
        if command is None or not command.idempotent:
            message += " (not retried: the command may have been executed)"
        return errors.ConnectionLostError(f"{message}: {reason}")

    def _after_reply(self, command: cmd.DashboardCommand[Any] | None, reply: str) -> None:
        if command is cmd.POLYSCOPE_VERSION:
            with contextlib.suppress(errors.Error):
                self.version_info = cmd.POLYSCOPE_VERSION.interpret(reply)


class DashboardBase(ClientBase):
    """What the blocking and asyncio dashboard clients share: the session, read as properties.

    The transports add the connection (``connected``) and perform the session's procedures.
    """

    def __init__(
        self,
        host: str,
        port: int = cmd.DASHBOARD_PORT,
        *,
        timeout: float = DEFAULT_TIMEOUT,
        max_line_length: int = cmd.DEFAULT_MAX_LINE_LENGTH,
    ) -> None:
        self.host = host
        self.port = port
        self._session = DashboardSession(
            host, port, timeout=timeout, max_line_length=max_line_length
        )
        self._init_transport()

    @property
    def timeout(self) -> float:
        """Seconds a reply may take (longer for slow commands such as ``load``)."""
        return self._session.timeout

    @timeout.setter
    def timeout(self, value: float) -> None:
        if value <= 0:
            raise errors.InvalidValueError(f"timeout must be positive, not {value}")
        self._session.timeout = value

    version_info = Forwarded[cmd.PolyscopeVersion | None](
        "_session.version_info",
        "The controller's ``PolyscopeVersion`` as read on connect (None if it did not answer).",
    )
    controller_version = Forwarded[ControllerVersion | None](
        "_session.controller_version",
        "The software version commands are gated by (None: not known, nothing is gated).",
    )
    discarded = Forwarded[deque[DiscardedLine]](
        "_session.discarded",
        "Lines received that answered no waiting command (strays, late replies), bounded.",
    )


def _show(value: Any) -> str:
    if isinstance(value, cmd.ProgramStateReply):
        return f"{value.state.value} {value.program}"
    name = getattr(value, "name", None)
    return str(name) if name is not None else str(value)
