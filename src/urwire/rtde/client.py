"""The blocking RTDE client: one socket, one thread, every operation bounded by a timeout."""

from __future__ import annotations

import contextlib
import socket
import time
from collections.abc import Iterable, Iterator, Mapping
from typing import Any, TypeVar

from urwire import errors
from urwire.connection import ConnectOnEnter, has_data, open_socket
from urwire.rtde import session
from urwire.rtde.packets import MessageLevel
from urwire.rtde.recipe import DataPackage, InputRecipe, OutputRecipe
from urwire.rtde.session import RTDE_PORT, RTDEBase

__all__ = ["RTDE_PORT", "RTDEClient"]

_RECV_SIZE = 1 << 16

T = TypeVar("T")


class RTDEClient(RTDEBase, ConnectOnEnter):
    """A blocking RTDE client.

    >>> with RTDEClient("127.0.0.1") as rtde:                       # doctest: +SKIP
    ...     recipe = rtde.setup_outputs(["timestamp", "actual_q"], frequency=125)
    ...     rtde.start()
    ...     print(rtde.receive().actual_q)

    With ``auto_reconnect=True`` a dropped connection is re-established with back-off by
    :meth:`receive`, :meth:`receive_latest` and :meth:`send`, and the whole setup (protocol,
    recipes, started state) is repeated; each outage is recorded in :attr:`gaps`.
    """

    def _init_transport(self) -> None:
        self._sock: socket.socket | None = None
        # The timeout last given to the socket: each settimeout() is a system call (it sets
        # the blocking mode), so the hot path only calls it when the value changes.
        self._sock_timeout: float | None = None

    # -- lifecycle -------------------------------------------------------------------------

    @property
    def connected(self) -> bool:
        return self._sock is not None

    def connect(self) -> None:
        """Connect, negotiate the protocol version (v2, else v1), read the controller version.

        A new connection starts with no recipes; :meth:`reconnect` repeats the previous setup.
        """
        self._session.reset()
        self._open()
        try:
            self._run(self._session.handshake())
        except BaseException:
            self.close()
            raise

    def close(self) -> None:
        """Close the connection; safe to call twice."""
        self._lost = None
        self._close_socket()

    def _close_socket(self) -> None:
        sock, self._sock = self._sock, None
        if sock is not None:
            with contextlib.suppress(OSError):
                sock.close()

    def _open(self) -> None:
        self._close_socket()
        self._session.new_connection()
        self._sock = open_socket(self.host, self.port, timeout=self.timeout, interface="RTDE")
        self._sock_timeout = None
        self._lost = None

    def _lose(self, cause: BaseException) -> None:
        """The connection broke: close it and remember why (operations then raise or reconnect)."""
        self._close_socket()
        if self._lost is None:
            self._lost = cause
            self._lost_at = time.monotonic()

    # -- setup -----------------------------------------------------------------------------

    def setup_outputs(self, names: Iterable[str], frequency: float | None = None) -> OutputRecipe:
        """Subscribe to output fields; ``frequency`` defaults to the controller's maximum."""
        return self._run(self._session.setup_outputs(names, frequency))

    def setup_inputs(self, names: Iterable[str]) -> InputRecipe:
        """Register an input recipe; several can be set up on one connection."""
        return self._run(self._session.setup_inputs(names))

    def start(self) -> None:
        """Start the output stream."""
        self._run(self._session.start())

    def pause(self) -> None:
        """Pause the output stream; packages that arrived before the reply stay receivable."""
        self._run(self._session.pause())

    # -- data ------------------------------------------------------------------------------

    def receive(self, timeout: float | None = None) -> DataPackage:
        """The next data package, in order; raises :class:`urwire.TimeoutError` if none arrives."""
        session = self._session
        if session.queue:
            return session.queue.popleft()
        if session.conn.pending_bytes:
            try:
                package = session.next_package()
            except errors.RemoteProtocolError as exc:
                self._lose(exc)
                raise
            if package is not None:
                return package
        # The hot path, in this one call: receive until a whole package is buffered (one recv
        # per package at 500 Hz).
        wait = self.timeout if timeout is None else timeout
        deadline = time.monotonic() + wait
        remaining = wait
        while True:
            sock = self._sock
            data = None
            if sock is not None and remaining > 0:
                if remaining != self._sock_timeout:
                    sock.settimeout(remaining)
                    self._sock_timeout = remaining
                try:
                    data = sock.recv(_RECV_SIZE)
                except TimeoutError:
                    data = None
                except OSError:
                    data = None  # _fill below reports the loss the usual way
            if data:
                try:
                    package = session.receive_package(data)
                except errors.RemoteProtocolError as exc:
                    self._lose(exc)
                    raise
            else:
                try:
                    self._fill(deadline, wait, "a data package")
                except errors.ConnectionLostError as exc:
                    if not self.auto_reconnect:
                        raise
                    self._reconnect_with_backoff(exc)
                    deadline = time.monotonic() + wait
                package = self._next_package()
            if package is not None:
                return package
            remaining = deadline - time.monotonic()

    def receive_many(
        self, max_packages: int | None = None, timeout: float | None = None
    ) -> list[DataPackage]:
        """Every package already received (at least one, waiting like :meth:`receive`), in order.

        For recorders and fleets: one call drains what arrived since the last, up to
        ``max_packages``; :func:`urwire.rtde.arrays.to_arrays` turns the list into columns.
        """
        if max_packages is not None and max_packages < 1:
            raise errors.InvalidValueError(f"max_packages must be >= 1, not {max_packages!r}")
        packages = [self.receive(timeout)]
        self._read_available()
        next_package = self._session.next_package
        limit = max_packages if max_packages is not None else -1
        try:
            while len(packages) != limit:
                package = next_package()
                if package is None:
                    break
                packages.append(package)
        except errors.RemoteProtocolError as exc:
            self._lose(exc)
            if not packages:
                raise
        return packages

    def receive_latest(self, timeout: float | None = None) -> DataPackage:
        """The newest package: everything already received is read, older ones are counted in
        :attr:`skipped`. Waits like :meth:`receive` when nothing has arrived."""
        self._read_available()
        package = self._session.latest_package()
        if package is not None:
            return package
        return self.receive(timeout)

    def __iter__(self) -> Iterator[DataPackage]:
        """Every data package until the client is closed; a lost connection raises
        ``ConnectionLostError`` (or reconnects, with ``auto_reconnect``)."""
        while True:
            if self._sock is None and self._lost is None:
                return  # closed (packages still buffered stay for receive())
            try:
                package = self.receive()
            except errors.NotConnectedError:
                return
            yield package

    def send(
        self, recipe: InputRecipe, values: Mapping[str, Any] | None = None, **fields: Any
    ) -> None:
        """Send an input package; every field of the recipe is sent.

        Fields not given keep the value last sent with this recipe (zero at first), except
        ``*_mask`` fields, which are zero unless given, so an old mask never re-applies a stale
        output.
        """
        if self._lost is not None and self.auto_reconnect:
            self._reconnect_with_backoff(self._lost)
        data = self._session.input_package(recipe, values, fields)
        try:
            self._sendall(data, "an input package")
        except errors.ConnectionLostError as exc:
            if not self.auto_reconnect:
                raise
            self._reconnect_with_backoff(exc)
            self._sendall(self._session.input_package(recipe, values, fields), "an input package")

    def send_message(
        self, text: str, source: str = "urwire", level: int = MessageLevel.INFO
    ) -> None:
        """Post a text message to the controller's log (levels: ``MessageLevel``)."""
        self._sendall(self._session.conn.send_message(text, source, int(level)), "a text message")

    # -- reconnect -------------------------------------------------------------------------

    def reconnect(self) -> None:
        """Reconnect once and repeat the whole setup: protocol, recipes (same objects) and start."""
        lost_at = self._lost_at if self._lost is not None else time.monotonic()
        self._open()
        try:
            self._run(self._session.restore())
        except BaseException as exc:
            self._lose(exc)
            self._lost_at = lost_at
            raise
        downtime = time.monotonic() - lost_at
        self._session.reconnected(downtime)
        session.logger.warning("RTDE reconnected to %s after %.2f s", self.where, downtime)

    def _reconnect_with_backoff(self, cause: BaseException) -> None:
        if self._lost is None:
            self._lose(cause)
        backoff = session.Backoff(self.reconnect_timeout, time.monotonic())
        while True:
            try:
                self.reconnect()
                return
            except session.RETRIABLE as exc:
                time.sleep(backoff.next_delay(time.monotonic(), exc, self.where))

    # -- internals -------------------------------------------------------------------------

    def _run(self, procedure: session.Procedure[T]) -> T:
        """Drive a session procedure: send each request, wait for its reply."""
        try:
            request = next(procedure)
            while True:
                request = procedure.send(self._request(request))
        except StopIteration as done:
            return done.value  # type: ignore[no-any-return]
        finally:
            procedure.close()

    def _request(self, request: session.Request) -> Any:
        self._sendall(request.data, request.what)
        deadline = time.monotonic() + self.timeout
        what = f"the reply to {request.what}"
        while True:
            try:
                reply = self._session.next_reply(request.reply)
            except errors.RemoteProtocolError as exc:
                self._lose(exc)
                raise
            if reply is not None:
                return reply
            self._fill(deadline, self.timeout, what)

    def _next_package(self) -> DataPackage | None:
        try:
            return self._session.next_package()
        except errors.RemoteProtocolError as exc:
            self._lose(exc)
            raise

    def _socket(self) -> socket.socket:
        if self._sock is not None:
            return self._sock
        raise self._unavailable()

    def _sendall(self, data: bytes, what: str) -> None:
        sock = self._socket()
        try:
            if self._sock_timeout != self.timeout:
                sock.settimeout(self.timeout)
                self._sock_timeout = self.timeout
            sock.sendall(data)
        except TimeoutError as exc:
            self._lose(exc)
            raise errors.TimeoutError(
                f"sending {what} to {self.where} took longer than {self.timeout} s"
            ) from None
        except OSError as exc:
            self._lose(exc)
            raise errors.ConnectionLostError(
                f"RTDE connection to {self.where} lost while sending {what}: {exc}"
            ) from exc

    def _fill(self, deadline: float, wait: float, what: str) -> None:
        """Read once from the socket into the protocol buffer, within the deadline."""
        sock = self._sock
        if sock is None:
            raise self._unavailable()
        while True:
            remaining = deadline - time.monotonic()
            if remaining <= 0:
                raise errors.TimeoutError(
                    f"waited {wait:g} s for {what} from {self.where}; none arrived"
                )
            sock.settimeout(remaining)
            self._sock_timeout = remaining
            try:
                data = sock.recv(_RECV_SIZE)
                break
            except TimeoutError:
                continue  # the loop re-checks the deadline
            except OSError as exc:
                self._lose(exc)
                raise errors.ConnectionLostError(
                    f"RTDE connection to {self.where} broke: {exc}"
                ) from exc
        if data:
            try:
                self._session.conn.receive_data(data)
                return
            except errors.RemoteProtocolError as exc:  # the buffer overflowed
                self._lose(exc)
                raise
        self._feed(data)

    def _feed(self, data: bytes) -> None:
        if not data:
            exc = errors.ConnectionLostError(
                f"the controller at {self.where} closed the RTDE connection"
            )
            self._lose(exc)
            raise exc
        try:
            self._session.conn.receive_data(data)
        except errors.RemoteProtocolError as exc:  # the buffer overflowed
            self._lose(exc)
            raise

    def _read_available(self) -> None:
        """Queue every package already received, without waiting; a loss is left for later."""
        session = self._session
        try:
            session.absorb_buffered()
            while self._sock is not None:
                if not has_data(self._sock):
                    return
                try:
                    data = self._sock.recv(_RECV_SIZE)
                except OSError as exc:
                    self._lose(exc)
                    return
                try:
                    self._feed(data)
                except errors.ConnectionLostError:
                    return
                session.absorb_buffered()
        except errors.RemoteProtocolError as exc:
            self._lose(exc)
            raise
