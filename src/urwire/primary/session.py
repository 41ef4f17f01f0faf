"""What a primary/secondary client keeps and decides, shared by the blocking and asyncio clients.

The transports only move bytes and wait. :class:`ClientSession` holds the rest: the stream
parser, the VERSION message, the newest :class:`~urwire.primary.robot_state.RobotState`, a bounded
log of robot messages and the :class:`Subscription` queues behind ``messages()``.
:class:`ProgramWatch` decides, message by message, whether a program sent by
``run_script`` has finished or failed. Script text is prepared here too
(:func:`script_bytes`, :func:`wrap_program`, :func:`prepare_program`). :class:`PrimaryBase` and
:class:`StreamBase` are the clients' and iterators' common parts that do no I/O.
"""

from __future__ import annotations

import itertools
import logging
import math
import re
import weakref
from collections import deque
from collections.abc import Callable, Iterable
from dataclasses import KW_ONLY, dataclass
from typing import Any, Generic, TypeVar

from urwire import errors
from urwire.client_base import ClientBase, ClosesOnExit
from urwire.enums import ReportLevel
from urwire.forwarding import Forwarded
from urwire.primary.messages import (
    PROGRAM_STARTED,
    PROGRAM_STOPPED,
    READ_ONLY_ERROR_CODE,
    ErrorCodeMessage,
    KeyMessage,
    RobotMessage,
    RuntimeExceptionMessage,
    VersionMessage,
)
from urwire.primary.packets import Message, PrimaryParser
from urwire.primary.robot_state import RobotState
from urwire.version import ControllerVersion

__all__ = [
    "BRAKE_RELEASE",
    "DEFAULT_MESSAGE_LOG",
    "DEFAULT_QUEUE_SIZE",
    "DEFAULT_TIMEOUT",
    "FATAL_REPORT_LEVELS",
    "POWER_OFF",
    "POWER_ON",
    "PRIMARY_PORT",
    "PROGRAM_STARTED",
    "PROGRAM_STOPPED",
    "READ_ONLY_ERROR_CODE",
    "SECONDARY_PORT",
    "STOP_PROGRAM",
    "UNLOCK_PROTECTIVE_STOP",
    "ClientSession",
    "PrimaryBase",
    "ProgramError",
    "ProgramWatch",
    "StreamBase",
    "Subscription",
    "check_program_name",
    "deadline_after",
    "prepare_program",
    "program_header",
    "script_bytes",
    "wrap_program",
]

logger = logging.getLogger("urwire.primary")

PRIMARY_PORT = 30001
SECONDARY_PORT = 30002
DEFAULT_TIMEOUT = 5.0
DEFAULT_MESSAGE_LOG = 200  # robot messages kept in ClientSession.recent_messages
DEFAULT_QUEUE_SIZE = 1000  # messages one messages() iterator buffers before dropping the oldest
MAX_WAIT_SLICE = 1.0  # a wait re-checks at least this often (also makes an infinite wait work)

# Lines the controller acts on itself (section 3.6 of the wire notes).
POWER_ON = "power on"
POWER_OFF = "power off"
BRAKE_RELEASE = "set robotmode run"
UNLOCK_PROTECTIVE_STOP = "set unlock protective stop"
STOP_PROGRAM = "stop program"

FATAL_REPORT_LEVELS = frozenset(
    {
        ReportLevel.FAULT,
        ReportLevel.CRITICAL_FAULT,
        ReportLevel.DEVL_FAULT,
        ReportLevel.DEVL_CRITICAL_FAULT,
    }
)

_NAME = re.compile(r"[A-Za-z_][A-Za-z0-9_]*")
_MAX_NAME_LENGTH = 31
_HEADER = re.compile(r"\s*(def|sec)\s+([A-Za-z_][A-Za-z0-9_]*)\s*\(\s*\)\s*:")
_generated_names = itertools.count(1)

_M = TypeVar("_M")
_C = TypeVar("_C")


# --- errors ----------------------------------------------------------------------------------


@dataclass(eq=False, repr=False)
class ProgramError(errors.ScriptError):
    """A program sent with ``run_script`` failed.

    ``line``/``column`` (1-based) are set when the controller reported a RUNTIME_EXCEPTION;
    ``code`` when it reported an ERROR_CODE. ``message`` is the robot message that said so.
    """

    program: str
    text: str
    message: RobotMessage
    _: KW_ONLY
    line: int | None = None
    column: int | None = None
    code: int | None = None

    def __post_init__(self) -> None:
        if self.line is not None:
            where = f"line {self.line}, column {self.column}: "
        elif self.code is not None:
            where = f"C{self.code}: "
        else:
            where = ""
        super().__init__(f"program {self.program!r} failed: {where}{self.text}")


# --- script text -----------------------------------------------------------------------------


def script_bytes(text: str) -> bytes:
    """UTF-8 bytes of ``text``, newline-terminated (the controller runs nothing unterminated)."""
    if not isinstance(text, str):
        raise errors.InvalidValueError(f"URScript must be a str, not {type(text).__name__}")
    if not text.strip():
        raise errors.InvalidValueError("URScript text is empty")
    if not text.endswith("\n"):
        text += "\n"
    return text.encode("utf-8")


def check_program_name(name: str) -> str:
    """Return ``name`` if it is a valid URScript program name (identifier, at most 31 chars)."""
    if not isinstance(name, str) or _NAME.fullmatch(name) is None:
        raise errors.InvalidValueError(
            f"program name {name!r} is not a URScript identifier ([A-Za-z_][A-Za-z0-9_]*)"
        )
    if len(name) > _MAX_NAME_LENGTH:
        raise errors.InvalidValueError(
            f"program name {name!r} has {len(name)} characters; at most {_MAX_NAME_LENGTH} allowed"
        )
    return name


def wrap_program(lines: str | Iterable[str], name: str) -> str:
    """``def name():`` around the statements (indented two spaces), ``end`` and a newline."""
    check_program_name(name)
    body = lines.splitlines() if isinstance(lines, str) else list(lines)
    out = [f"def {name}():"]
    for line in body:
        if not isinstance(line, str):
            raise errors.InvalidValueError(f"program lines must be str, not {type(line).__name__}")
        for part in line.splitlines() or [""]:
            out.append(f"  {part}" if part.strip() else "")
    out.append("end")
    return "\n".join(out) + "\n"


def program_header(text: str) -> tuple[str, str] | None:
    """``("def" | "sec", name)`` if the first code line opens a program, else None."""
    for line in text.splitlines():
        code = line.strip()
        if not code or code.startswith("#"):
            continue
        match = _HEADER.match(line)
        if match is None:
            return None
        return match.group(1), match.group(2)
    return None


def prepare_program(text: str, name: str | None = None) -> tuple[str, str]:
    """``(name, program text)`` for ``run_script``.

    A ``def name():`` program is sent as it is (``name``, if given, must match); anything else
    is taken as statements and wrapped into ``def <name>():``, with a generated ``urwire_<n>``
    name if none is given. A ``sec`` program gives no feedback and is refused.
    """
    if not isinstance(text, str) or not text.strip():
        raise errors.InvalidValueError("URScript text is empty")
    header = program_header(text)
    if header is not None:
        keyword, found = header
        if keyword == "sec":
            raise errors.InvalidValueError(
                f"secondary program {found!r} gives no feedback to wait for; use send_script()"
            )
        if name is not None and name != found:
            raise errors.InvalidValueError(f"the program is named {found!r}, not {name!r}")
        return found, text if text.endswith("\n") else text + "\n"
    if name is None:
        name = f"urwire_{next(_generated_names)}"
    return name, wrap_program(text, name)


# --- subscriptions ---------------------------------------------------------------------------


class Subscription(Generic[_M]):
    """A bounded queue of the messages one ``messages()`` iterator has not taken yet.

    When full, the oldest message is dropped and counted in :attr:`dropped`. It ends (after its
    queue is drained) when the connection closes or is replaced, or raises the connection's
    :class:`~urwire.errors.ConnectionLostError` when the connection broke.
    """

    def __init__(self, kinds: tuple[type[Any], ...] | None, size: int, after: int = 0) -> None:
        if size < 1:
            raise errors.InvalidValueError(f"a message queue needs room for 1 message, not {size}")
        self.kinds = kinds
        self.after = after  # the stream offset its messages end after (see ClientSession.subscribe)
        self.queue: deque[_M] = deque(maxlen=size)
        self.dropped = 0
        self.finished = False
        self._error: BaseException | None = None
        self._ending = False

    def wants(self, message: Message) -> bool:
        return self.kinds is None or isinstance(message, self.kinds)

    def offer(self, message: _M) -> None:
        if self._ending or self.finished:
            return
        if len(self.queue) == self.queue.maxlen:
            self.dropped += 1
        self.queue.append(message)

    def fail(self, error: BaseException) -> None:
        """The connection broke: raise ``error`` once the queue is drained."""
        if not self._ending:
            self._error = error
            self._ending = True

    def end(self) -> None:
        """The connection closed: finish once the queue is drained."""
        self._ending = True

    def poll(self) -> _M | None:
        """The next queued message, or None (check :attr:`finished`: None then means the end)."""
        if self.queue:
            return self.queue.popleft()
        if self._ending and not self.finished:
            self.finished = True
            error, self._error = self._error, None
            if error is not None:
                raise error
        return None


# --- the session -----------------------------------------------------------------------------


class ClientSession:
    """One primary/secondary client's state: feed it bytes, ask it for the state and messages."""

    def __init__(
        self,
        where: str,
        *,
        message_log_size: int = DEFAULT_MESSAGE_LOG,
        queue_size: int = DEFAULT_QUEUE_SIZE,
    ) -> None:
        self.where = where
        self.queue_size = queue_size
        self.parser = PrimaryParser()
        self.version_message: VersionMessage | None = None
        self.latest_state: RobotState | None = None
        self.states_received = 0
        self.recent_messages: deque[RobotMessage] = deque(maxlen=message_log_size)
        self.decode_errors = 0
        self.bytes_received = 0  # on this connection; a message's end is an offset in that count
        self.connected = False
        self.lost: errors.ConnectionLostError | None = None
        self._subscriptions: weakref.WeakSet[Subscription[Any]] = weakref.WeakSet()

    # -- connection lifecycle -------------------------------------------------------------

    def new_connection(self) -> None:
        """Start over for a new connection; iterators of the previous one end."""
        self._end_subscriptions()
        self.parser = PrimaryParser()
        self.bytes_received = 0
        self.version_message = None
        self.latest_state = None
        self.connected = True
        self.lost = None

    def connection_lost(self, cause: BaseException | str) -> errors.ConnectionLostError:
        """The connection broke; waiters and iterators get the returned error from now on."""
        if self.lost is not None:
            return self.lost
        if isinstance(cause, errors.ConnectionLostError):
            error = cause
        else:
            error = errors.ConnectionLostError(f"the connection to {self.where} was lost: {cause}")
            if isinstance(cause, BaseException):
                error.__cause__ = cause
        self.lost = error
        for sub in list(self._subscriptions):
            sub.fail(error)
        return error

    def close(self) -> None:
        """The client closed the connection; iterators end after their queued messages."""
        self.connected = False
        self.lost = None
        self._end_subscriptions()

    def _end_subscriptions(self) -> None:
        for sub in list(self._subscriptions):
            sub.end()
        self._subscriptions = weakref.WeakSet()

    def check(self) -> None:
        """Raise ConnectionLostError (broken) or NotConnectedError (closed, never opened)."""
        if self.lost is not None:
            raise self.lost
        if not self.connected:
            raise errors.NotConnectedError(f"not connected to {self.where}")

    # -- what arrived ---------------------------------------------------------------------

    @property
    def version(self) -> ControllerVersion | None:
        message = self.version_message
        return message.version if message is not None else None

    def receive_data(self, data: bytes) -> list[Message]:
        """Parse received bytes; file and return every complete message.

        A message whose content does not decode is logged, counted in :attr:`decode_errors`
        and skipped. A broken frame header raises RemoteProtocolError: the stream cannot be
        re-synchronised, so the transport must end the connection.
        """
        parser = self.parser
        parser.receive_data(data)
        self.bytes_received += len(data)
        received: list[Message] = []
        while True:
            before = parser.buffered
            try:
                message = parser.next_message()
            except errors.RemoteProtocolError as exc:
                if parser.buffered == before:  # nothing consumed: the framing itself is broken
                    raise
                self.decode_errors += 1
                logger.warning(
                    "skipping a message from %s that does not decode: %s", self.where, exc
                )
                continue
            if message is None:
                return received
            self._file(message, self.bytes_received - parser.buffered)
            received.append(message)

    def _file(self, message: Message, end: int) -> None:
        if isinstance(message, RobotState):
            self.latest_state = message
            self.states_received += 1
        elif isinstance(message, RobotMessage):
            if isinstance(message, VersionMessage):
                self.version_message = message
            self.recent_messages.append(message)
            logger.debug("robot message from %s: %r", self.where, message)
        for sub in list(self._subscriptions):
            if end > sub.after and sub.wants(message):
                sub.offer(message)

    def subscribe(
        self,
        kinds: tuple[type[Any], ...] | None = None,
        size: int | None = None,
        *,
        unread: int = 0,
    ) -> Subscription[Any]:
        """A queue of every later message (of ``kinds``, if given); held weakly here.

        ``unread``: bytes that had arrived before the subscription but were not yet given to
        :meth:`receive_data` (an asyncio client's socket after a blocked event loop); the
        messages that end within them were sent before it, so it does not get them.
        """
        self.check()
        size = self.queue_size if size is None else size
        sub: Subscription[Any] = Subscription(kinds, size, self.bytes_received + unread)
        self._subscriptions.add(sub)
        return sub

    def unsubscribe(self, sub: Subscription[Any]) -> None:
        self._subscriptions.discard(sub)
        sub.end()


def message_kinds(kind: type[Any] | tuple[type[Any], ...] | None) -> tuple[type[Any], ...] | None:
    """Normalise a ``kind=`` argument (a class or tuple of classes) for :meth:`subscribe`."""
    if kind is None:
        return None
    kinds = kind if isinstance(kind, tuple) else (kind,)
    for item in kinds:
        if not isinstance(item, type):
            raise errors.InvalidValueError(f"kind must be a message class, not {item!r}")
    return kinds


# --- waiting for a program -------------------------------------------------------------------


class ProgramWatch:
    """Follows robot messages until the program ``name`` has started and stopped.

    :meth:`feed` returns True at ``PROGRAM_XXX_STOPPED`` (after ``PROGRAM_XXX_STARTED``) of this
    program and raises :class:`ProgramError` at a RUNTIME_EXCEPTION, at an ERROR_CODE of level
    FAULT or worse, or at C210 (the interface is read-only). A STOPPED seen before STARTED is an
    earlier program of the same name being replaced, and is ignored.
    """

    def __init__(self, name: str) -> None:
        self.name = name
        self.started = False
        self.finished = False

    @property
    def waiting_for(self) -> str:
        title = PROGRAM_STOPPED if self.started else PROGRAM_STARTED
        return f"{title} of program {self.name!r}"

    def feed(self, message: Message) -> bool:
        if self.finished:
            return True
        if isinstance(message, KeyMessage):
            if message.text != self.name:
                return False
            if message.title == PROGRAM_STARTED:
                self.started = True
            elif message.title == PROGRAM_STOPPED and self.started:
                self.finished = True
        elif isinstance(message, RuntimeExceptionMessage):
            raise ProgramError(
                self.name, message.text, message, line=message.line, column=message.column
            )
        elif isinstance(message, ErrorCodeMessage) and (
            message.report_level in FATAL_REPORT_LEVELS or message.code == READ_ONLY_ERROR_CODE
        ):
            raise ProgramError(self.name, message.text, message, code=message.code)
        return self.finished


# --- what both clients share ----------------------------------------------------------------


def deadline_after(timeout: float, now: float) -> float:
    """The clock reading at which a wait of ``timeout`` seconds (``math.inf``: none) from ``now``
    ends; the transports pass their own clock (``time.monotonic()``)."""
    if math.isnan(timeout) or timeout < 0:
        raise errors.InvalidValueError(f"timeout must be a non-negative number, not {timeout}")
    return now + timeout


class PrimaryBase(ClientBase):
    """What the blocking and asyncio primary clients share: settings and what the controller sent.

    The transports add the connection (``connected``) and the waiting.
    """

    def __init__(
        self,
        host: str,
        port: int | None = None,
        *,
        timeout: float = DEFAULT_TIMEOUT,
        secondary: bool = False,
        message_log_size: int = DEFAULT_MESSAGE_LOG,
        queue_size: int = DEFAULT_QUEUE_SIZE,
    ) -> None:
        if not timeout > 0 or not math.isfinite(timeout):
            raise errors.InvalidValueError(f"timeout must be a positive number, not {timeout}")
        self.host = host
        self.port = port if port is not None else (SECONDARY_PORT if secondary else PRIMARY_PORT)
        self.secondary = secondary
        self.timeout = timeout
        self._session = ClientSession(
            f"{host}:{self.port}", message_log_size=message_log_size, queue_size=queue_size
        )
        self._init_transport()

    @property
    def interface(self) -> str:
        return "secondary" if self.secondary else "primary"

    # -- what the controller sent ----------------------------------------------------------

    @property
    def version_message(self) -> VersionMessage:
        """The VERSION message received on connecting."""
        message = self._session.version_message
        if message is None:
            raise errors.NotConnectedError(
                f"no VERSION message from {self.where} yet: connect() first"
            )
        return message

    @property
    def version(self) -> ControllerVersion:
        """The controller software version from the VERSION message."""
        return self.version_message.version

    latest_state = Forwarded[RobotState | None](
        "_session.latest_state",
        "The newest robot state received, without waiting or checking the connection.",
    )
    recent_messages = Forwarded[deque[RobotMessage]](
        "_session.recent_messages", "The robot messages received (bounded; oldest dropped first)."
    )
    decode_errors = Forwarded[int](
        "_session.decode_errors", "Messages skipped because their content did not decode."
    )

    def _wait_slice(self, deadline: float, wait: float, what: str, now: float) -> float:
        """How long the next wait for ``what`` may last at ``now``; raises once ``deadline`` has
        passed.

        Checks the connection first, so a broken or closed one raises instead of waiting.
        """
        self._session.check()
        remaining = deadline - now
        if remaining <= 0:
            raise errors.TimeoutError(
                f"waited {wait:g} s for {what} from {self.where}; none arrived"
            )
        return min(remaining, MAX_WAIT_SLICE)

    def _matching_state(
        self, sub: Subscription[Any], predicate: Callable[[RobotState], bool]
    ) -> RobotState | None:
        """The first queued state for which ``predicate`` is true, or None to wait for more.

        The states before it are taken; raises once the subscription has ended.
        """
        while True:
            state: RobotState | None = sub.poll()
            if state is None:
                break
            if predicate(state):
                return state
        if sub.finished:
            self._session.check()
            raise errors.NotConnectedError(
                "the connection was replaced while waiting for a robot state"
            )
        return None

    def _program_done(self, sub: Subscription[Any], watch: ProgramWatch) -> bool:
        """Feed the queued robot messages to ``watch``; True once the program has stopped.

        Raises :class:`ProgramError` when it failed, and once the subscription has ended.
        """
        while True:
            message = sub.poll()
            if message is None:
                break
            if watch.feed(message):
                return True
        if sub.finished:
            self._session.check()
            raise errors.NotConnectedError(
                f"the client closed while waiting for {watch.waiting_for}"
            )
        return False


class StreamBase(ClosesOnExit, Generic[_C, _M]):
    """What both clients' message iterators share: the queue, its drop count, ``with`` closing."""

    def __init__(self, client: _C, sub: Subscription[_M], timeout: float) -> None:
        self._client = client
        self._sub = sub
        self.timeout = timeout

    @property
    def dropped(self) -> int:
        """Messages dropped because the queue was full (the consumer was too slow)."""
        return self._sub.dropped

    def close(self) -> None:
        """Stop receiving messages (iteration ends)."""
        raise NotImplementedError
