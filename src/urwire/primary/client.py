"""The blocking primary/secondary interface client (ports 30001/30002).

A background reader thread parses the stream the controller sends (VERSION first, then ROBOT_STATE
at 10 Hz and robot messages as they happen); the caller's thread only sends URScript and waits,
each wait bounded by a timeout. The decisions are in :mod:`urwire.primary.session`, shared with
the asyncio client.
"""

from __future__ import annotations

import contextlib
import socket
import threading
import time
from collections.abc import Callable, Iterator
from typing import Any

from typing_extensions import TypeVar

from urwire import errors
from urwire.connection import ConnectOnEnter, open_socket
from urwire.primary.methods import PrimaryMethods, Procedure, Until, next_message
from urwire.primary.packets import Message
from urwire.primary.session import (
    PRIMARY_PORT,
    SECONDARY_PORT,
    ProgramError,
    StreamBase,
    deadline_after,
    logger,
    message_kinds,
    wrap_program,
)
from urwire.procedure import drive
from urwire.twin import Blocking

__all__ = [
    "PRIMARY_PORT",
    "SECONDARY_PORT",
    "MessageStream",
    "PrimaryClient",
    "ProgramError",
    "wrap_program",
]

_RECV_SIZE = 1 << 16

_M = TypeVar("_M", default=Message)  # a stream of every kind unless asked for one
T = TypeVar("T")


class MessageStream(StreamBase["PrimaryClient", _M], Iterator[_M]):
    """Every message received after it was created, in order (see :meth:`PrimaryClient.messages`).

    ``next()`` waits at most ``timeout`` seconds for a message and raises
    :class:`urwire.TimeoutError` if none arrives. Iteration ends when the client is closed or
    reconnected; a broken connection raises :class:`~urwire.errors.ConnectionLostError` once the
    messages received before the break have been taken.
    """

    def __iter__(self) -> MessageStream[_M]:
        return self

    def __next__(self) -> _M:
        client = self._client
        deadline = deadline_after(self.timeout, time.monotonic())
        with client._cond:
            while (message := next_message(self._sub, StopIteration)) is None:
                client._wait(deadline, self.timeout, "a message")
            return message

    def close(self) -> None:
        """Stop receiving messages (iteration ends)."""
        with self._client._cond:
            self._client._session.unsubscribe(self._sub)


class PrimaryClient(PrimaryMethods, Blocking, ConnectOnEnter):
    """A blocking client of the primary (30001) or secondary (30002) interface.

    >>> with PrimaryClient("127.0.0.1") as primary:                     # doctest: +SKIP
    ...     print(primary.version, primary.state().robot_mode_data.robot_mode)
    ...     primary.run_script('textmsg("hello")', timeout=10)

    ``connect()`` returns once the controller's VERSION message has arrived. Every wait is
    bounded (``timeout`` unless given) and raises :class:`urwire.TimeoutError` naming what it
    waited for. Once the connection drops, :meth:`state`, :meth:`messages` and the senders raise
    :class:`~urwire.errors.ConnectionLostError` until :meth:`reconnect`.
    """

    def _init_transport(self) -> None:
        self._cond = threading.Condition()
        self._send_lock = threading.Lock()
        self._sock: socket.socket | None = None
        self._reader: threading.Thread | None = None
        self._stopping = threading.Event()

    # -- lifecycle -------------------------------------------------------------------------

    @property
    def connected(self) -> bool:
        """True while the connection is open and not known to be broken."""
        return self._sock is not None and self._session.lost is None

    def connect(self) -> None:
        """Connect and wait (at most ``timeout``) for the controller's VERSION message."""
        self._shutdown()
        try:
            sock = open_socket(
                self.host,
                self.port,
                timeout=self.timeout,
                interface=f"the {self.interface} interface",
            )
        except errors.Error:
            self._closed_session()
            raise
        with self._cond:
            self._session.new_connection()
            self._sock = sock
        self._stopping = threading.Event()
        reader = threading.Thread(
            target=self._read_loop,
            args=(sock, self._stopping),
            name=f"urwire-primary-{self.where}",
            daemon=True,
        )
        self._reader = reader
        reader.start()
        try:
            self._act(
                self._waiting_for(
                    lambda: self._session.version_message is not None,
                    self.timeout,
                    "the VERSION message",
                )
            )
        except BaseException:
            self.close()
            raise

    def close(self) -> None:
        """Close the connection and stop (join) the reader thread; safe to call twice."""
        self._shutdown()
        self._closed_session()

    def _closed_session(self) -> None:
        with self._cond:
            self._session.close()
            self._cond.notify_all()

    def reconnect(self) -> None:
        """Close the connection (if any) and connect again; iterators of the old one end."""
        self.connect()

    def _shutdown(self) -> None:
        """Stop the reader thread and close the socket, if any."""
        self._stopping.set()
        with self._cond:
            sock, self._sock = self._sock, None
        if sock is not None:
            with contextlib.suppress(OSError):
                sock.shutdown(socket.SHUT_RDWR)
        reader, self._reader = self._reader, None
        if reader is not None and reader is not threading.current_thread():
            reader.join(self.timeout)
            if reader.is_alive():  # pragma: no cover - recv() is woken by the shutdown
                logger.warning("the %s reader thread did not stop", self.where)
        if sock is not None:
            with contextlib.suppress(OSError):
                sock.close()

    # -- what the controller sent ----------------------------------------------------------

    def messages(
        self, timeout: float | None = None, *, kind: type[_M] | tuple[type[_M], ...] | None = None
    ) -> MessageStream[_M]:
        """An iterator over every message received from now on (robot states included).

        ``kind`` keeps only messages of that class (or classes), e.g. ``kind=RobotMessage``.
        Each ``next()`` waits at most ``timeout`` (``math.inf``: no limit). The iterator buffers
        up to ``queue_size`` messages; beyond that the oldest are dropped (``.dropped``).
        """
        wait = self.timeout if timeout is None else timeout
        deadline_after(wait, time.monotonic())
        kinds = message_kinds(kind)
        with self._cond:
            sub = self._session.subscribe(kinds)
        return MessageStream(self, sub, wait)

    # -- sending URScript ------------------------------------------------------------------

    def send_script_blocking(
        self, text: str, timeout: float | None = None, *, name: str | None = None
    ) -> None:
        """The same as :meth:`run_script` (its earlier name, kept)."""
        self.run_script(text, timeout, name=name)

    def _act(self, procedure: Procedure[T]) -> T:
        return drive(procedure, self._perform)

    def _locked(self, action: Callable[[], T]) -> T:
        with self._cond:
            return action()

    def _until(self, request: Until) -> Any:
        with self._cond:
            while (found := request.found()) is None:
                self._wait(request.deadline, request.budget, request.what())
            return found

    def _send(self, data: bytes, what: str) -> None:
        with self._cond:
            self._session.check()
            sock = self._sock
        if sock is None:  # pragma: no cover - check() raises first
            raise errors.NotConnectedError(f"not connected to {self.where}")
        with self._send_lock:
            try:
                sock.sendall(data)
            except TimeoutError:
                # Part of the text may have gone out; the controller would read what follows
                # as its continuation, so the connection cannot be used any more.
                error = errors.TimeoutError(
                    f"sending {what} to {self.where} took longer than {self.timeout:g} s"
                )
                self._lose(error, sock)
                raise error from None
            except OSError as exc:
                lost = self._lose(exc, sock)
                raise lost from exc

    def _lose(self, cause: BaseException, sock: socket.socket) -> errors.ConnectionLostError:
        with self._cond:
            if self._sock is not sock:  # already replaced or closed
                return errors.ConnectionLostError(f"the connection to {self.where} was closed")
            error = self._session.connection_lost(cause)
            self._cond.notify_all()
        with contextlib.suppress(OSError):
            sock.shutdown(socket.SHUT_RDWR)
        return error

    def _wait(self, deadline: float, wait: float, what: str) -> None:
        """One bounded wait on the condition (held by the caller)."""
        self._cond.wait(self._wait_slice(deadline, wait, what, time.monotonic()))

    def _read_loop(self, sock: socket.socket, stopping: threading.Event) -> None:
        """The reader thread: feed the session until EOF, an error, or close()."""
        while not stopping.is_set():
            try:
                data = sock.recv(_RECV_SIZE)
            except TimeoutError:
                continue  # a quiet controller is not an error; waiters have their own deadlines
            except OSError as exc:
                if not stopping.is_set():
                    self._lose(exc, sock)
                return
            if not data:
                if not stopping.is_set():
                    self._lose(
                        errors.ConnectionLostError(
                            f"the controller at {self.where} closed the {self.interface} connection"
                        ),
                        sock,
                    )
                return
            with self._cond:
                if self._sock is not sock:
                    return
                try:
                    self._session.receive_data(data)
                except errors.RemoteProtocolError as exc:
                    error = self._session.connection_lost(exc)
                    self._cond.notify_all()
                    logger.error("%s", error)
                    with contextlib.suppress(OSError):
                        sock.shutdown(socket.SHUT_RDWR)
                    return
                self._cond.notify_all()
