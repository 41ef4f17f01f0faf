"""``InterpreterClient``: interpreter mode (port 30020), blocking."""

from __future__ import annotations

import socket
import time
from typing import Any, TypeVar

from urwire import errors
from urwire.connection import ConnectOnEnter, open_socket
from urwire.interpreter import protocol as proto
from urwire.interpreter._base import INTERFACE, InterpreterMethods, Line, Procedure
from urwire.link import Linked
from urwire.procedure import Clock, Sleep, drive
from urwire.twin import Blocking

__all__ = ["InterpreterClient"]

T = TypeVar("T")


class InterpreterClient(InterpreterMethods, Linked[socket.socket], Blocking, ConnectOnEnter):
    """Feed URScript statements, one per line, into a program that called ``interpreter_mode()``.

    :meth:`execute` returns the id the controller acknowledged the statement with, or raises
    :class:`urwire.InterpreterError` with the controller's reason when it discarded it.

    >>> with InterpreterClient("192.168.1.10") as interpreter:        # doctest: +SKIP
    ...     last = interpreter.execute("movej([0, -1.57, 0, -1.57, 0, 0], a=1, v=1)")
    ...     interpreter.wait_executed(last, timeout=10)
    """

    def connect(self) -> None:
        if self._link is None:
            self._link = open_socket(
                self.host, self.port, timeout=self.timeout, interface=INTERFACE
            )
            self._session = proto.ClientSession()

    def close(self) -> None:
        sock = self._unlink()
        if sock is not None:
            sock.close()

    def request(self, line: str, timeout: float | None = None) -> proto.Reply:
        """Send one line and return its reply (a discard is returned, not raised)."""
        if self._link is None:
            raise errors.NotConnectedError(f"{self._where()}: not connected (call connect() first)")
        budget = self.timeout if timeout is None else timeout
        pending, data = self._session.send(line)
        try:
            self._link.sendall(data)
        except OSError as exc:
            self.close()
            raise errors.ConnectionLostError(f"{self._where()}: sending failed: {exc}") from exc
        deadline = time.monotonic() + budget
        while pending.reply is None:
            remaining = deadline - time.monotonic()
            if remaining <= 0:
                raise self._timeout(pending.text, budget)
            self._link.settimeout(remaining)
            try:
                data = self._link.recv(65536)
            except TimeoutError:
                continue
            except OSError as exc:
                self.close()
                raise errors.ConnectionLostError(f"{self._where()}: {exc}") from exc
            if not data:
                self.close()
                raise errors.ConnectionLostError(f"{self._where()}: the controller closed it")
            self._session.receive(data)
        return pending.reply

    def _act(self, procedure: Procedure[T]) -> T:
        return drive(procedure, self._perform)

    def _perform(self, request: Line | Sleep | Clock) -> Any:
        if isinstance(request, Sleep):
            return time.sleep(request.seconds)
        if isinstance(request, Clock):
            return time.monotonic()
        return self.request(request.text, request.timeout)
