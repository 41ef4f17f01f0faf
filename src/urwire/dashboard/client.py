"""The blocking dashboard client: one socket, one reply line per command, every wait bounded.

This module only moves bytes: what to send, how replies are matched, when to reconnect or retry
and how ``wait=True`` polls are decided by :class:`~urwire.dashboard.session.DashboardSession`,
whose procedures :meth:`DashboardClient._run` performs. The command methods come from the table
(:mod:`urwire.dashboard._methods`).
"""

from __future__ import annotations

import contextlib
import socket
import threading
import time
from typing import Any, TypeVar

from urwire import errors
from urwire.connection import ConnectOnEnter, has_data, open_socket
from urwire.dashboard import session
from urwire.dashboard._methods import DashboardCommands
from urwire.dashboard.session import TIMED_OUT, DashboardBase, Dropped
from urwire.twin import Blocking

T = TypeVar("T")

_RECV_SIZE = 1 << 16


class DashboardClient(DashboardBase, DashboardCommands, Blocking, ConnectOnEnter):
    """A blocking client of the dashboard server (port 29999).

    >>> with DashboardClient("127.0.0.1") as dashboard:            # doctest: +SKIP
    ...     dashboard.power_on(wait=True)
    ...     dashboard.brake_release(wait=True)
    ...     dashboard.load("/programs/pick.urp", wait=True)
    ...     dashboard.play()

    Each method sends one command and returns its typed result; a failure reply raises
    :class:`~urwire.errors.DashboardError`, a command the controller's version lacks raises
    :class:`~urwire.errors.VersionError` before anything is sent. State-changing methods accept
    ``wait=True`` to poll (every 50 ms) until the resulting state is reached, within ``timeout``
    seconds (default 60); ``timeout`` then bounds the reply and the wait together. Threads may
    share a client: commands are sent one at a time.
    """

    def _init_transport(self) -> None:
        self._sock: socket.socket | None = None
        self._lock = threading.Lock()

    # -- lifecycle ---------------------------------------------------------------------------------

    @property
    def connected(self) -> bool:
        return self._sock is not None

    def connect(self) -> None:
        """Connect, check the greeting and read the controller version (``PolyscopeVersion``)."""
        self._run(self._session.connect())

    def close(self) -> None:
        """Close the connection (no automatic reconnect afterwards); safe to call twice."""
        self._session.closed = True
        self._drop()

    # -- commands ----------------------------------------------------------------------------------

    def send(self, command: str, *, timeout: float | None = None) -> str:
        """Send one raw command line and return the reply line as received (no interpretation)."""
        return self._run(self._session.send(command, timeout=timeout))

    def execute(self, line: str, *, wait: bool = False, timeout: float | None = None) -> Any:
        """Run a command given as text (``"power on"``, ``"load x.urp"``) with its typed result.

        Unlike :meth:`send`, a failure reply raises :class:`~urwire.errors.DashboardError`, and
        ``wait=True`` waits for the state a state-changing command leads to.
        """
        return self._run(self._session.execute(line, wait=wait, timeout=timeout))

    # -- transport ---------------------------------------------------------------------------------

    def _run(self, procedure: session.Procedure[T]) -> T:
        """Perform a procedure's requests; the lock is held except while it sleeps."""
        run = session.Run(procedure)
        with self._lock:
            while (request := run.next_request()) is not None:
                if isinstance(request, session.Sleep):
                    self._lock.release()
                    try:
                        time.sleep(request.seconds)
                    finally:
                        self._lock.acquire()
                    continue
                try:
                    run.succeeded(self._perform(request))
                except Exception as exc:  # the procedure decides what a failure means
                    run.failed(exc)
        return run.result

    def _perform(self, request: session.Request) -> Any:
        if isinstance(request, session.Exchange):
            return self._exchange(request)
        if isinstance(request, session.Drain):
            return self._drain()
        if isinstance(request, session.Clock):
            return time.monotonic()
        if isinstance(request, session.Open):
            self._sock = open_socket(
                self.host, self.port, timeout=self.timeout, interface="the dashboard server"
            )
            return None
        if isinstance(request, session.Close):
            self._drop()
            return None
        raise AssertionError(f"unknown request {request!r}")  # pragma: no cover

    def _drop(self) -> None:
        """Close the socket and forget what is pending on it."""
        sock, self._sock = self._sock, None
        self._session.connection_closed()
        if sock is not None:
            with contextlib.suppress(OSError):
                sock.close()

    def _drain(self) -> bool:
        """Feed everything already received to the session; False if the connection is unusable."""
        sock = self._sock
        if sock is None:
            return False
        try:
            while has_data(sock):
                data = sock.recv(_RECV_SIZE)
                if not data:
                    return False
                self._session.receive_data(data)
        except (OSError, errors.RemoteProtocolError):
            return False
        return True

    def _exchange(self, request: session.Exchange) -> str | Dropped | object:
        sock = self._sock
        if sock is None:
            return Dropped("not connected")
        try:
            if request.data:
                sock.settimeout(request.timeout)
                sock.sendall(request.data)
        except (BrokenPipeError, ConnectionResetError) as exc:  # refused: nothing went out
            return Dropped(exc.strerror or str(exc), unread=True)
        except OSError as exc:
            return Dropped(exc.strerror or str(exc))
        pending = request.pending
        deadline = time.monotonic() + request.timeout
        heard = False  # anything from the server since the command went out
        while pending.reply is None:
            remaining = deadline - time.monotonic()
            if remaining <= 0:
                return TIMED_OUT
            sock.settimeout(remaining)
            try:
                data = sock.recv(_RECV_SIZE)
            except TimeoutError:
                return TIMED_OUT
            except ConnectionResetError as exc:
                return Dropped(exc.strerror or str(exc), unread=not heard)
            except OSError as exc:
                return Dropped(exc.strerror or str(exc))
            if not data:
                return Dropped("closed by the server")
            heard = True
            try:
                self._session.receive_data(data)
            except errors.RemoteProtocolError as exc:
                return Dropped(str(exc), exc)
        return pending.reply
