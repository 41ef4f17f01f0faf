"""The asyncio primary/secondary client: the blocking ``PrimaryClient``'s API as coroutines.

Bytes are parsed as the event loop receives them (over an ``asyncio.Protocol``), so the newest
robot state and every message iterator stay current while tasks wait. The decisions are in
:mod:`urwire.primary.session`, shared with the blocking client.
"""

from __future__ import annotations

import asyncio
import time
import warnings
from collections.abc import Callable
from typing import Any

from typing_extensions import TypeVar

from urwire import errors
from urwire.connection import (
    AsyncConnectOnEnter,
    ClientStream,
    StreamHolder,
    open_transport,
    unread_bytes,
)
from urwire.primary.methods import (
    Locked,
    PrimaryMethods,
    Procedure,
    Send,
    Until,
    next_message,
)
from urwire.primary.packets import Message
from urwire.primary.session import (
    StreamBase,
    deadline_after,
    logger,
    message_kinds,
)
from urwire.procedure import Clock, drive_async
from urwire.twin import Awaiting

__all__ = ["AsyncMessageStream", "AsyncPrimaryClient"]

_M = TypeVar("_M", default=Message)  # a stream of every kind unless asked for one
T = TypeVar("T")


class AsyncMessageStream(StreamBase["AsyncPrimaryClient", _M]):
    """Every message received after it was created (see :meth:`AsyncPrimaryClient.messages`).

    Each ``__anext__`` waits at most ``timeout`` seconds and raises :class:`urwire.TimeoutError`
    if no message arrives. Iteration ends when the client is closed or reconnected; a broken
    connection raises :class:`~urwire.errors.ConnectionLostError` once the messages received
    before the break have been taken.
    """

    def __aiter__(self) -> AsyncMessageStream[_M]:
        return self

    async def __anext__(self) -> _M:
        deadline = deadline_after(self.timeout, time.monotonic())
        while (message := next_message(self._sub, StopAsyncIteration)) is None:
            await self._client._wait(deadline, self.timeout, "a message")
        return message

    def close(self) -> None:
        """Stop receiving messages (iteration ends)."""
        self._client._session.unsubscribe(self._sub)


class AsyncPrimaryClient(PrimaryMethods, Awaiting, StreamHolder, AsyncConnectOnEnter):
    """An asyncio client of the primary (30001) or secondary (30002) interface.

    >>> async with AsyncPrimaryClient("127.0.0.1") as primary:          # doctest: +SKIP
    ...     state = await primary.state()
    ...     await primary.run_script('textmsg("hello")', timeout=10)

    The methods of :class:`~urwire.primary.client.PrimaryClient`, as coroutines; every wait is
    bounded and raises :class:`urwire.TimeoutError` naming what it waited for.
    """

    def _init_transport(self) -> None:
        self._waiters: set[asyncio.Future[None]] = set()

    # -- lifecycle -------------------------------------------------------------------------

    @property
    def connected(self) -> bool:
        """True while the connection is open and not known to be broken."""
        return self._stream is not None and self._session.lost is None

    async def connect(self) -> None:
        """Connect and wait (at most ``timeout``) for the controller's VERSION message."""
        await self._shutdown()
        self._session.new_connection()
        self._wake()
        generation = self._generation
        try:
            await open_transport(
                lambda: ClientStream(self, generation),
                self.host,
                self.port,
                timeout=self.timeout,
                interface=f"the {self.interface} interface",
            )
        except errors.Error:
            self._generation += 1  # a connection completing late is closed on arrival
            self._closed_session()
            raise
        try:
            await self._act(
                self._waiting_for(
                    lambda: self._session.version_message is not None,
                    self.timeout,
                    "the VERSION message",
                )
            )
        except BaseException:
            await self.close()
            raise

    async def close(self) -> None:
        """Close the connection (waiting at most ``timeout`` for it); safe to call twice."""
        await self._shutdown()
        self._closed_session()

    async def reconnect(self) -> None:
        """Close the connection (if any) and connect again; iterators of the old one end."""
        await self.connect()

    def _closed_session(self) -> None:
        self._session.close()
        self._wake()

    async def _shutdown(self) -> None:
        stream = self._detach()
        if stream is not None:
            await stream.close_within(self.timeout)

    def _lose(self, cause: BaseException) -> errors.ConnectionLostError:
        stream = self._stream
        error = self._session.connection_lost(cause)
        if stream is not None:
            stream.abort()
        self._wake()
        return error

    # -- protocol callbacks ----------------------------------------------------------------

    def _on_data(self, stream: ClientStream, data: bytes) -> None:
        if stream is not self._stream or self._session.lost is not None:
            return
        try:
            self._session.receive_data(data)
        except errors.RemoteProtocolError as exc:
            logger.error("%s", self._lose(exc))
            return
        self._wake()

    def _on_lost(self, stream: ClientStream, exc: Exception | None) -> None:
        if stream is not self._stream:
            return
        cause: BaseException = exc or errors.ConnectionLostError(
            f"the controller at {self.where} closed the {self.interface} connection"
        )
        self._lose(cause)

    # -- waiting ---------------------------------------------------------------------------

    def _wake(self) -> None:
        waiters, self._waiters = self._waiters, set()
        for waiter in waiters:
            if not waiter.done():
                waiter.set_result(None)

    async def _wait(self, deadline: float, wait: float, what: str) -> None:
        """Wait for the next change (data, loss, close), at most until ``deadline``."""
        wait_slice = self._wait_slice(deadline, wait, what, time.monotonic())
        waiter: asyncio.Future[None] = asyncio.get_running_loop().create_future()
        self._waiters.add(waiter)
        try:
            await asyncio.wait_for(waiter, wait_slice)
        except asyncio.TimeoutError:
            pass
        finally:
            self._waiters.discard(waiter)

    # -- what the controller sent ----------------------------------------------------------

    def messages(
        self, timeout: float | None = None, *, kind: type[_M] | tuple[type[_M], ...] | None = None
    ) -> AsyncMessageStream[_M]:
        """An async iterator over every message received from now on (robot states included).

        Not a coroutine: ``async for msg in client.messages(kind=RobotMessage): ...``. See
        :meth:`PrimaryClient.messages <urwire.primary.client.PrimaryClient.messages>`.
        """
        wait = self.timeout if timeout is None else timeout
        deadline_after(wait, time.monotonic())
        stream = self._stream
        transport = stream.transport if stream is not None else None
        # After a blocked loop, messages sent before this call may still wait in the socket.
        unread = unread_bytes(transport) if transport is not None else 0
        sub = self._session.subscribe(message_kinds(kind), unread=unread)
        return AsyncMessageStream(self, sub, wait)

    # -- sending URScript ------------------------------------------------------------------

    async def send_script_blocking(
        self, text: str, timeout: float | None = None, *, name: str | None = None
    ) -> None:
        """Deprecated: the old name of :meth:`run_script` (nothing blocks in this client)."""
        warnings.warn(
            "AsyncPrimaryClient.send_script_blocking() is deprecated; use run_script()",
            DeprecationWarning,
            stacklevel=2,
        )
        await self.run_script(text, timeout, name=name)

    async def _act(self, procedure: Procedure[T]) -> T:
        return await drive_async(procedure, self._perform)

    def _perform(self, request: Send | Locked | Until | Clock) -> Any:
        if isinstance(request, Locked):  # a subscription taken now starts from the newest state
            return self._after_reading(request.action)
        return super()._perform(request)

    async def _after_reading(self, action: Callable[[], T]) -> T:
        await self._read_pending()
        return action()

    async def _until(self, request: Until) -> Any:
        await self._read_pending()
        while (found := request.found()) is None:
            await self._wait(request.deadline, request.budget, request.what())
        return found

    async def _send(self, data: bytes, what: str) -> None:
        self._session.check()
        stream = self._stream
        if stream is None or stream.transport is None:  # pragma: no cover - check() raises
            raise errors.NotConnectedError(f"not connected to {self.where}")
        stream.transport.write(data)
        if not await stream.drain(self.timeout):
            error = errors.TimeoutError(
                f"sending {what} to {self.where} took longer than {self.timeout:g} s"
            )
            if stream is self._stream:
                self._lose(error)
            raise error
        if stream is self._stream:
            self._session.check()
