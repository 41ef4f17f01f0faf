"""What the blocking and asyncio interpreter-mode clients share: replies become values or errors."""

from __future__ import annotations

from collections.abc import Generator
from dataclasses import dataclass
from typing import Any, TypeVar

from urwire import errors
from urwire.interpreter import protocol as proto
from urwire.procedure import Clock, Sleep, polling
from urwire.twin import presets, procedure

T = TypeVar("T")

DEFAULT_TIMEOUT = 5.0
POLL_INTERVAL = 0.01  # seconds between state queries of wait_executed()
INTERFACE = "interpreter mode"


@dataclass(frozen=True)
class Line:
    """Send ``text`` and wait (at most ``timeout`` s, None: the client's) for its reply."""

    text: str
    timeout: float | None = None


Procedure = Generator[Line | Sleep | Clock, Any, T]


class InterpreterBase:
    def __init__(self, host: str, port: int = proto.PORT, *, timeout: float = DEFAULT_TIMEOUT):
        if timeout <= 0:
            raise errors.InvalidValueError(f"timeout must be > 0 s, got {timeout}")
        self.host = host
        self.port = port
        self.timeout = timeout
        self._session = proto.ClientSession()
        self._init_transport()

    def _init_transport(self) -> None:
        """Set up the transport's own state; called at the end of ``__init__``."""

    def _where(self) -> str:
        return f"{INTERFACE} at {self.host}:{self.port}"

    @staticmethod
    def _statement_id(statement: str, reply: proto.Reply) -> int:
        if reply.kind is proto.ReplyKind.DISCARD:
            raise errors.InterpreterError(statement, reply.value)
        if reply.kind is not proto.ReplyKind.ACK:
            raise errors.RemoteProtocolError(
                f"{INTERFACE}: {statement!r} answered by {reply.line!r}"
            )
        return reply.number

    @staticmethod
    def _keyword(keyword: proto.Keyword | str) -> str:
        text = proto.Keyword(keyword).value
        return text

    def _timeout(self, text: str, timeout: float) -> errors.TimeoutError:
        return errors.TimeoutError(f"{self._where()}: no reply to {text!r} within {timeout} s")

    def _not_executed(self, statement_id: int, timeout: float, last: int) -> errors.TimeoutError:
        return errors.TimeoutError(
            f"{self._where()}: statement {statement_id} not executed within {timeout} s "
            f"(last executed: {last})"
        )


# The state keywords with a method of their own, and what that method returns.
_ANSWERS = {
    proto.Keyword.SKIPBUFFER: "Skip the statements received but not started; returns how many.",
    proto.Keyword.STATE_LAST_INTERPRETED: (
        "The largest id of a statement that has been interpreted."
    ),
    proto.Keyword.STATE_LAST_EXECUTED: "The largest id of a statement that has started executing.",
    proto.Keyword.STATE_LAST_CLEARED: "The id of the last ``clear_interpreter()``.",
    proto.Keyword.STATE_UNEXECUTED: (
        "How many statements are queued and not started (what skipbuffer would skip)."
    ),
}


def _answer(self: InterpreterMethods, keyword: proto.Keyword) -> Procedure[int]:
    return self._stating(keyword)


_answering = presets(_answer, _ANSWERS)


class InterpreterMethods(InterpreterBase):
    """The statements and queries of both interpreter clients (awaited on the asyncio one)."""

    def _executing(self, statement: str, timeout: float | None) -> Procedure[int]:
        reply = yield Line(statement, timeout)
        return self._statement_id(proto.check_statement(statement), reply)

    def _stating(
        self, keyword: proto.Keyword | str, timeout: float | None = None
    ) -> Procedure[int]:
        reply: proto.Reply = yield Line(self._keyword(keyword), timeout)
        return reply.number

    @procedure
    def execute(self, statement: str, timeout: float | None = None) -> Procedure[int]:
        """Send a statement; returns its id once acknowledged (interpreted, not yet run)."""
        return self._executing(statement, timeout)

    @procedure
    def clear(self, timeout: float | None = None) -> Procedure[int]:
        """``clear_interpreter()``: forget what was interpreted so far (resets the cap)."""
        return self._executing(proto.CLEAR_INTERPRETER, timeout)

    @procedure
    def end(self, timeout: float | None = None) -> Procedure[int]:
        """``end_interpreter()``: the program's ``interpreter_mode()`` call returns."""
        return self._executing(proto.END_INTERPRETER, timeout)

    @procedure
    def state(self, keyword: proto.Keyword | str, timeout: float | None = None) -> Procedure[int]:
        """The number the controller answers a state keyword with."""
        return self._stating(keyword, timeout)

    @procedure
    def abort(self) -> Procedure[None]:
        """Abort the movej/movel being executed (even one the program itself started)."""
        yield from self._stating(proto.Keyword.ABORT)

    @procedure
    def wait_executed(self, statement_id: int, timeout: float | None = None) -> Procedure[None]:
        """Wait until statement ``statement_id`` has been executed (started, as the controller
        reports it); to know a motion has finished, wait for a statement sent after it."""
        budget = self.timeout if timeout is None else timeout
        query = Line(self._keyword(proto.Keyword.STATE_LAST_EXECUTED))
        done, reply = yield from polling(
            query, lambda reply: reply.number >= statement_id, budget, POLL_INTERVAL
        )
        if not done:
            raise self._not_executed(statement_id, budget, reply.number)

    # The state keywords with a method of their own (see _ANSWERS).
    skip_buffer = _answering(proto.Keyword.SKIPBUFFER)
    last_interpreted = _answering(proto.Keyword.STATE_LAST_INTERPRETED)
    last_executed = _answering(proto.Keyword.STATE_LAST_EXECUTED)
    last_cleared = _answering(proto.Keyword.STATE_LAST_CLEARED)
    unexecuted = _answering(proto.Keyword.STATE_UNEXECUTED)
