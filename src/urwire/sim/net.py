"""The simulator's networking: one selector thread for every listening port and connection.

Writes never block: what the kernel does not take is kept in the connection's buffer and flushed on
the next control step; a client whose buffer grows past a limit has stopped reading and is dropped,
as the controller does, without disturbing the others.
"""

from __future__ import annotations

import contextlib
import logging
import math
import selectors
import socket
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

logger = logging.getLogger("urwire.sim")

SETTLE_ROUNDS = 10  # selector rounds settle() waits at most while clients keep sending
SEND_BUFFER = 256 * 1024  # a bounded kernel buffer, so a client that stops reading shows soon


@dataclass(frozen=True)
class DropLimits:
    """When a client counts as not reading and is dropped: too much queued, or for too long."""

    max_backlog: int  # bytes queued for the client
    stall_timeout: float  # seconds the client may leave queued data unread


WALL_CLOCK_LIMITS = DropLimits(max_backlog=1 << 20, stall_timeout=1.0)
# On the virtual clock one advance() may produce seconds of packages at once, and wall-clock
# seconds say nothing about whether a client reads: only a much larger backlog drops it.
VIRTUAL_CLOCK_LIMITS = DropLimits(max_backlog=64 << 20, stall_timeout=math.inf)


class Connection:
    """One accepted client socket with a non-blocking, buffered, thread-safe writer."""

    def __init__(
        self, sock: socket.socket, peer: Any, limits: DropLimits, owner: object = None
    ) -> None:
        self.sock = sock
        self.peer = peer
        self.owner = owner
        self.limits = limits
        self._backlog_since: float | None = None
        self.lock = threading.Lock()
        self.closed = False
        self.handler: Any = None
        self._out = bytearray()
        self.on_close: list[Callable[[Connection], None]] = []
        # Called (lock held) when data starts waiting in the buffer, so the I/O loop sends it
        # as soon as the socket takes it instead of at the next control step.
        self.on_backlog: Callable[[Connection], None] | None = None

    def write(self, data: bytes, *, lossy: bool = False) -> bool:
        """Queue and try to send; False if the connection is (now) closed.

        ``lossy`` data (a state stream whose next packet supersedes this one) is skipped while
        earlier data is still queued, and never counts against the client as not reading.
        """
        with self.lock:
            if self.closed:
                return False
            if lossy:
                return self._write_lossy_locked(data)
            if self._out:
                self._out += data
            else:
                try:
                    sent = self.sock.send(data)
                except (BlockingIOError, InterruptedError):
                    sent = 0
                except OSError:
                    self._close_locked()
                    return False
                if sent < len(data):
                    self._out += data[sent:]
                    self._backlog_started()
            return self._check_backlog_locked()

    def _backlog_started(self) -> None:
        if self.on_backlog is not None:
            self.on_backlog(self)

    def _write_lossy_locked(self, data: bytes) -> bool:
        if self._out:
            try:
                sent = self.sock.send(self._out)
            except (BlockingIOError, InterruptedError):
                return True
            except OSError:
                self._close_locked()
                return False
            del self._out[:sent]
            if self._out:
                return True
        try:
            sent = self.sock.send(data)
        except (BlockingIOError, InterruptedError):
            return True
        except OSError:
            self._close_locked()
            return False
        if sent < len(data):
            self._out += data[sent:]  # finish this packet first, so the stream stays framed
            self._backlog_started()
        return True

    def _check_backlog_locked(self) -> bool:
        if not self._out:
            self._backlog_since = None
            return True
        now = time.monotonic()
        if self._backlog_since is None:
            self._backlog_since = now
        stalled = now - self._backlog_since
        limits = self.limits
        if len(self._out) > limits.max_backlog or stalled > limits.stall_timeout:
            logger.warning(
                "dropping %s: it stopped reading (%d bytes queued for %.1f s)",
                self.peer,
                len(self._out),
                stalled,
            )
            self._close_locked()
            return False
        return True

    def flush(self) -> None:
        with self.lock:
            if self.closed or not self._out:
                return
            try:
                sent = self.sock.send(self._out)
            except (BlockingIOError, InterruptedError):
                return
            except OSError:
                self._close_locked()
                return
            del self._out[:sent]
            if sent:  # progress: the client reads, just slowly
                self._backlog_since = time.monotonic() if self._out else None
            self._check_backlog_locked()

    @property
    def backlog(self) -> int:
        return len(self._out)

    def close(self) -> None:
        with self.lock:
            self._close_locked()

    def _close_locked(self) -> None:
        if self.closed:
            return
        self.closed = True
        for callback in self.on_close:
            try:
                callback(self)
            except Exception:  # pragma: no cover - a handler bug must not kill the loop
                logger.exception("error in close handler of %s", self.peer)
        with contextlib.suppress(OSError):
            self.sock.close()


Handler = Any  # object with .on_data(conn, data) and optional .on_connect(conn)


class IOLoop:
    """Accepts on several listening sockets and feeds each connection's bytes to its handler."""

    def __init__(self) -> None:
        self._selector = selectors.DefaultSelector()
        self._thread: threading.Thread | None = None
        self._stop = threading.Event()
        self._listeners: list[socket.socket] = []
        self.connections: set[Connection] = set()
        self._lock = threading.Lock()
        self._owners: dict[socket.socket, object] = {}  # listener -> the simulator it serves
        self._want_write: set[Connection] = set()
        # settle(): selector rounds completed, the last one that found nothing to do
        self._rounds = 0
        self._quiet_round = -1
        self._settle_need = -1  # the quiet round the waiters need; the loop polls until then
        self._settle_limit = -1  # ... or until this round, whichever comes first
        self._settled = threading.Condition()
        self._wake_r, self._wake_w = socket.socketpair()
        self._wake_r.setblocking(False)
        self._selector.register(self._wake_r, selectors.EVENT_READ, None)

    def listen(
        self,
        host: str,
        port: int,
        make_handler: Callable[[Connection], Handler],
        *,
        owner: object = None,
        virtual_time: bool = False,
    ) -> int:
        """Bind a listening socket; returns the port actually bound (for port 0).

        ``owner`` groups listeners and their connections for :meth:`close_owner` and
        :meth:`drop_all`; ``virtual_time`` connections are only dropped for a very large backlog.
        """
        family = socket.AF_INET6 if ":" in host else socket.AF_INET
        sock = socket.socket(family, socket.SOCK_STREAM)
        sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        try:
            sock.bind((host, port))
        except OSError:
            sock.close()
            raise
        sock.listen(16)
        sock.setblocking(False)
        with self._lock:
            self._listeners.append(sock)
            self._owners[sock] = owner
        limits = VIRTUAL_CLOCK_LIMITS if virtual_time else WALL_CLOCK_LIMITS
        self._selector.register(sock, selectors.EVENT_READ, ("listen", make_handler, owner, limits))
        self._wake()
        return int(sock.getsockname()[1])

    def start(self) -> None:
        self._thread = threading.Thread(target=self._run, name="urwire-sim-io", daemon=True)
        self._thread.start()

    def stop(self) -> None:
        self._stop.set()
        self._wake()
        if self._thread is not None:
            self._thread.join(timeout=5)
        for sock in self._listeners:
            with contextlib.suppress(OSError):
                sock.close()
        for conn in list(self.connections):
            conn.close()
        self._selector.close()
        self._wake_r.close()
        self._wake_w.close()

    def drop_all(self, owner: object = None) -> None:
        """Close every client connection (of ``owner``, if given); listeners stay open."""
        with self._lock:
            conns = [c for c in self.connections if owner is None or c.owner is owner]
        for conn in conns:
            conn.close()

    def close_owner(self, owner: object) -> None:
        """Close the listeners of ``owner`` and every connection they accepted."""
        with self._lock:
            listeners = [s for s in self._listeners if self._owners.get(s) is owner]
            for sock in listeners:
                self._listeners.remove(sock)
                del self._owners[sock]
        for sock in listeners:
            with contextlib.suppress(KeyError, ValueError, OSError):
                self._selector.unregister(sock)
            with contextlib.suppress(OSError):
                sock.close()
        self.drop_all(owner)

    def settle(self, timeout: float = 2.0) -> bool:
        """Wait until what clients sent before this call has been read and handled.

        True once a selector round that began after the call found nothing to read. A client
        that never stops sending cannot hold the caller: after a few busy rounds (each reads
        every readable socket) it returns anyway; False if ``timeout`` passed first.
        """
        thread = self._thread
        if thread is None or not thread.is_alive() or thread is threading.current_thread():
            return True
        deadline = time.monotonic() + timeout
        with self._settled:
            start = self._rounds
            self._settle_need = max(self._settle_need, start + 2)
            self._settle_limit = max(self._settle_limit, start + SETTLE_ROUNDS)
        self._wake()
        with self._settled:
            while self._quiet_round < start + 2 and self._rounds < start + SETTLE_ROUNDS:
                remaining = deadline - time.monotonic()
                if remaining <= 0 or self._stop.is_set():
                    return False
                self._settled.wait(remaining)
        return True

    def _polling(self) -> bool:
        """Whether a settle() waits: then the loop polls instead of sleeping in select."""
        return self._quiet_round < self._settle_need and self._rounds < self._settle_limit

    def _wake(self) -> None:
        with contextlib.suppress(OSError):
            self._wake_w.send(b"\0")

    def _run(self) -> None:
        while not self._stop.is_set():
            try:
                events = self._selector.select(timeout=0.0 if self._polling() else 0.5)
            except (OSError, ValueError):
                if self._stop.is_set():
                    return
                raise
            busy = False
            for key, mask in events:
                if key.data is None:
                    with contextlib.suppress(OSError):
                        self._wake_r.recv(4096)
                elif key.data[0] == "listen":
                    _, make_handler, owner, limits = key.data
                    self._accept(key.fileobj, make_handler, owner, limits)  # type: ignore[arg-type]
                    busy = True
                else:
                    busy = True
                    conn = key.data[1]
                    if mask & selectors.EVENT_WRITE:
                        self._flush(conn)
                    if mask & selectors.EVENT_READ and not conn.closed:
                        self._read(conn)
            self._watch_writes()
            with self._settled:
                self._rounds += 1
                if not busy:
                    self._quiet_round = self._rounds
                if self._settle_need >= 0:
                    self._settled.notify_all()
                    if not self._polling():
                        self._settle_need = self._settle_limit = -1

    def _note_backlog(self, conn: Connection) -> None:
        with self._lock:
            self._want_write.add(conn)
        self._wake()

    def _watch_writes(self) -> None:
        """Ask the selector for writability of connections whose data waits in a buffer."""
        with self._lock:
            if not self._want_write:
                return
            conns, self._want_write = self._want_write, set()
        for conn in conns:
            if conn.closed or not conn.backlog:
                continue
            with contextlib.suppress(KeyError, ValueError, OSError):
                self._selector.modify(
                    conn.sock, selectors.EVENT_READ | selectors.EVENT_WRITE, ("conn", conn)
                )

    def _flush(self, conn: Connection) -> None:
        conn.flush()
        if not conn.closed and not conn.backlog:
            with contextlib.suppress(KeyError, ValueError, OSError):
                self._selector.modify(conn.sock, selectors.EVENT_READ, ("conn", conn))

    def _accept(
        self,
        listener: socket.socket,
        make_handler: Callable[[Connection], Handler],
        owner: object,
        limits: DropLimits,
    ) -> None:
        try:
            sock, peer = listener.accept()
        except (BlockingIOError, InterruptedError, OSError):
            return
        sock.setblocking(False)
        with contextlib.suppress(OSError):
            sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
            sock.setsockopt(socket.SOL_SOCKET, socket.SO_SNDBUF, SEND_BUFFER)
        conn = Connection(sock, peer, limits, owner)
        conn.on_close.append(self._forget)
        conn.on_backlog = self._note_backlog
        with self._lock:
            self.connections.add(conn)
        self._selector.register(sock, selectors.EVENT_READ, ("conn", conn))
        try:
            conn.handler = make_handler(conn)
            on_connect = getattr(conn.handler, "on_connect", None)
            if on_connect is not None:
                on_connect(conn)
        except Exception:
            logger.exception("error setting up connection from %s", peer)
            conn.close()

    def _read(self, conn: Connection) -> None:
        try:
            data = conn.sock.recv(65536)
        except (BlockingIOError, InterruptedError):
            return
        except OSError:
            data = b""
        if not data:
            conn.close()
            return
        try:
            conn.handler.on_data(conn, data)
        except Exception:
            logger.exception("error handling data from %s", conn.peer)
            conn.close()

    def _forget(self, conn: Connection) -> None:
        with self._lock:
            self.connections.discard(conn)
            self._want_write.discard(conn)
        with contextlib.suppress(KeyError, ValueError, OSError):
            self._selector.unregister(conn.sock)
