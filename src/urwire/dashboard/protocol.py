"""The dashboard server's wire protocol (port 29999): line framing, what a command is, reply values.

Sans-IO and standard library only. Every message is one ``\\n``-terminated line. A
:class:`DashboardCommand` knows its text, the versions that have it, its reply patterns and how a
reply becomes a typed value; the table of every command is :mod:`urwire.dashboard.commands`.

A reply is a failure if it matches one of the command's known failure texts, the generic
``could not understand: '...'`` / ``Failed to execute: ...``, or no success pattern at all
(controllers answer unknown refusals, e.g. "not in remote control", with free text). Reply
patterns match case-insensitively.
"""

from __future__ import annotations

import re
from collections.abc import Callable
from dataclasses import dataclass
from enum import Enum
from typing import Any, Generic, NamedTuple, TypeVar

from urwire.enums import ProgramState
from urwire.errors import DashboardError, InvalidValueError, RemoteProtocolError, VersionError
from urwire.version import ControllerVersion

__all__ = [
    "DASHBOARD_PORT",
    "DEFAULT_MAX_LINE_LENGTH",
    "DEFAULT_WAIT_TIMEOUT",
    "GREETING",
    "POLL_INTERVAL",
    "DashboardCommand",
    "LineBuffer",
    "PolyscopeVersion",
    "ProgramStateReply",
    "TimeoutClass",
    "UserRole",
    "WaitCondition",
    "encode_line",
]

T = TypeVar("T")

DASHBOARD_PORT = 29999
GREETING = "Connected: Universal Robots Dashboard Server"
DEFAULT_MAX_LINE_LENGTH = 16384
POLL_INTERVAL = 0.05
"""Seconds between the state polls of ``wait=True``."""
DEFAULT_WAIT_TIMEOUT = 60.0
"""Seconds ``wait=True`` waits for the target state when the caller gives no timeout."""


class TimeoutClass(Enum):
    """How long a command's reply may take; the value is the default in seconds."""

    QUERY = 5.0
    LOAD = 60.0
    FLIGHT_REPORT = 180.0
    SUPPORT_FILE = 600.0


class UserRole(str, Enum):
    """CB3 user roles of ``setUserRole`` / ``getUserRole``."""

    PROGRAMMER = "PROGRAMMER"
    OPERATOR = "OPERATOR"
    NONE = "NONE"
    LOCKED = "LOCKED"
    RESTRICTED = "RESTRICTED"

    def __str__(self) -> str:
        return self.value


class ProgramStateReply(NamedTuple):
    """The reply to ``programState``: the state and the program name as reported."""

    state: ProgramState
    program: str


class PolyscopeVersion(NamedTuple):
    """The reply to ``PolyscopeVersion``: the software version and its build date text."""

    version: ControllerVersion
    build_date: str | None = None


# -- line framing ----------------------------------------------------------------------------------


class LineBuffer:
    """Split a byte stream into lines on ``\\n``; trailing ``\\r`` and whitespace are removed.

    A line (or an unterminated tail) longer than ``max_line_length`` bytes raises
    :class:`~urwire.errors.RemoteProtocolError`, after which the buffer is empty.
    """

    def __init__(self, max_line_length: int = DEFAULT_MAX_LINE_LENGTH) -> None:
        if max_line_length < 1:
            raise InvalidValueError(f"max_line_length must be positive, not {max_line_length}")
        self.max_line_length = max_line_length
        self._buffer = bytearray()

    @property
    def pending_bytes(self) -> int:
        """Bytes received after the last complete line."""
        return len(self._buffer)

    def clear(self) -> None:
        self._buffer.clear()

    def feed(self, data: bytes) -> list[str]:
        """Add received bytes; return the lines they complete, in order."""
        self._buffer += data
        *complete, rest = self._buffer.split(b"\n")
        for raw in (*complete, rest):
            if len(raw) > self.max_line_length:
                self._buffer.clear()
                raise RemoteProtocolError(
                    f"dashboard line longer than the maximum line length of "
                    f"{self.max_line_length} bytes"
                )
        self._buffer = bytearray(rest)
        return [raw.decode("utf-8", errors="replace").rstrip() for raw in complete]


def encode_line(text: str) -> bytes:
    """One line on the wire: ``text`` plus ``\\n``, UTF-8 encoded."""
    if "\n" in text or "\r" in text:
        raise InvalidValueError(f"a dashboard line must not contain line breaks: {text!r}")
    try:
        return text.encode("utf-8") + b"\n"
    except UnicodeEncodeError:
        raise InvalidValueError(f"a dashboard line must be valid text: {text!r}") from None


# -- the command table -----------------------------------------------------------------------------


@dataclass(frozen=True)
class WaitCondition(Generic[T]):
    """A state to poll for after a state-changing command: query until ``accept`` says yes."""

    query: DashboardCommand[T]
    accept: Callable[[T], bool]
    description: str


@dataclass(frozen=True, eq=False, repr=False)
class DashboardCommand(Generic[T]):
    """One dashboard command: its text, availability, reply patterns and result parser."""

    name: str
    """Python name of the client method, e.g. ``power_on``."""
    text: str
    """The fixed words as sent, e.g. ``load installation``."""
    argument: str | None
    """Placeholder name of the argument that follows the text, or None."""
    min_cb3: ControllerVersion | None
    """First CB-series version with the command (None: not on CB3)."""
    min_eseries: ControllerVersion | None
    """First e-Series version with the command (None: not on e-Series)."""
    success: tuple[re.Pattern[str], ...]
    failure: tuple[re.Pattern[str], ...]
    parser: Callable[[re.Match[str]], T]
    timeout_class: TimeoutClass = TimeoutClass.QUERY
    idempotent: bool = False
    """True for pure queries, which may be retried after a reconnect."""
    success_text: str | None = None
    """The fixed success reply, for commands that have one."""
    normalize_argument: Callable[[str], str] | None = None
    wait_for: Callable[[str | None], WaitCondition[Any]] | None = None
    doc: str = ""
    """The docstring of the client method made from this entry (both clients)."""
    returns: str = "None"
    """The client method's return annotation, as written in its signature."""
    argument_type: str = "str"
    """The annotation of the client method's argument, as written in its signature."""

    def __repr__(self) -> str:
        return f"<DashboardCommand {self.usage!r}>"

    @property
    def usage(self) -> str:
        """The command as documented, e.g. ``load <program>``."""
        return self.text if self.argument is None else f"{self.text} <{self.argument}>"

    @property
    def takes_timeout(self) -> bool:
        """True if the client method has a ``timeout`` keyword (waits, or slow replies)."""
        return self.wait_for is not None or self.timeout_class is not TimeoutClass.QUERY

    def argument_text(self, value: str) -> str:
        """The argument as it is sent: normalised (``Manual`` -> ``manual``) and checked."""
        return self.normalize_argument(value) if self.normalize_argument else value

    def build_line(self, argument: str | None = None) -> str:
        """The command line to send (without ``\\n``); checks the argument."""
        if self.argument is None:
            if argument is not None:
                raise InvalidValueError(f"dashboard command {self.text!r} takes no argument")
            return self.text
        if argument is None:
            raise InvalidValueError(f"dashboard command {self.text!r} needs <{self.argument}>")
        if not isinstance(argument, str):
            raise InvalidValueError(
                f"<{self.argument}> of {self.text!r} must be a string, "
                f"not {type(argument).__name__}"
            )
        value = self.argument_text(argument)
        if "\n" in value or "\r" in value:
            raise InvalidValueError(
                f"<{self.argument}> of {self.text!r} must not contain line breaks: {value!r}"
            )
        line = f"{self.text} {value}"
        encode_line(line)  # refuse text that cannot go on the wire before anything is sent
        return line

    # -- version gating

    def minimum_for(self, version: ControllerVersion) -> ControllerVersion | None:
        """The first version of ``version``'s series with the command (None: not on it)."""
        return self.min_eseries if version.is_eseries else self.min_cb3

    def is_available(self, version: ControllerVersion) -> bool:
        minimum = self.minimum_for(version)
        return minimum is not None and version >= minimum

    def check_available(self, version: ControllerVersion) -> None:
        """Raise :class:`~urwire.errors.VersionError` if ``version`` lacks this command."""
        minimum = self.minimum_for(version)
        series = "e-Series" if version.is_eseries else "CB3"
        if minimum is None:
            raise VersionError(
                f"dashboard command {self.text!r} is not available on {series} controllers "
                f"(the controller is {version})"
            )
        if version < minimum:
            raise VersionError(
                f"dashboard command {self.text!r} needs {series} {minimum} or later; "
                f"the controller is {version}"
            )

    # -- replies

    def is_failure(self, reply: str) -> bool:
        """True if ``reply`` is one of the known failure texts of this command."""
        text = reply.strip()
        return any(p.fullmatch(text) for p in self.failure)

    def recognizes(self, reply: str) -> bool:
        """True if ``reply`` is a known success or failure text of this command."""
        text = reply.strip()
        return any(p.fullmatch(text) for p in (*self.failure, *self.success))

    def interpret(self, reply: str, command_line: str | None = None) -> T:
        """The typed result of a reply; :class:`~urwire.errors.DashboardError` for a failure.

        A reply that matches a success pattern but carries an unknown value (e.g. a robot mode
        this library does not know) raises :class:`~urwire.errors.RemoteProtocolError`.
        """
        text = reply.strip()
        shown = command_line if command_line is not None else self.text
        if self.is_failure(text):
            raise DashboardError(shown, text)
        for pattern in self.success:
            match = pattern.fullmatch(text)
            if match is not None:
                return self.parser(match)
        raise DashboardError(shown, text)

    def wait_condition(self, argument: str | None = None) -> WaitCondition[Any] | None:
        """What ``wait=True`` polls for after this command, or None."""
        return self.wait_for(argument) if self.wait_for is not None else None
