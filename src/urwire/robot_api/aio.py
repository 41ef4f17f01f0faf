"""``AsyncRobotAPIClient``: the PolyScope X Robot API over HTTP, asyncio (httpx)."""

from __future__ import annotations

import asyncio
import time
from typing import Any, TypeVar

import httpx

from urwire.connection import AsyncConnectOnEnter
from urwire.errors import NotConnectedError
from urwire.link import Linked
from urwire.procedure import Clock, Sleep, drive_async
from urwire.robot_api import protocol as proto
from urwire.robot_api._base import Procedure, RobotAPIMethods
from urwire.twin import Awaiting

T = TypeVar("T")

__all__ = ["AsyncRobotAPIClient"]


class AsyncRobotAPIClient(
    RobotAPIMethods, Linked[httpx.AsyncClient], Awaiting, AsyncConnectOnEnter
):
    """The asyncio twin of :class:`~urwire.robot_api.RobotAPIClient` (same methods, awaited).

    ``connect()`` reads ``/openapi.json`` for the API version; every call then checks that the
    controller's version has its endpoint. A refusal raises :class:`urwire.RobotAPIError`
    with the controller's reason (for example that remote control is required).

    >>> async with AsyncRobotAPIClient("192.168.1.10") as api:   # doctest: +SKIP
    ...     await api.power_on(wait=True)
    ...     await api.play(wait=True)
    """

    async def connect(self) -> None:
        if self._link is not None:
            return
        self._link = httpx.AsyncClient(**self._http_options())
        try:
            self.api_version = await self.call(proto.get_openapi())
        except BaseException:
            await self.close()
            raise

    async def close(self) -> None:
        http = self._unlink()
        if http is not None:
            await http.aclose()

    async def call(self, call: proto.Call[T]) -> T:
        """Run one :class:`~urwire.robot_api.protocol.Call` and return its value."""
        if self._link is None:
            raise NotConnectedError(f"{self._where()}: not connected (call connect() first)")
        method, path, body, headers = self._prepare(call)
        try:
            reply = await self._link.request(method, path, content=body or None, headers=headers)
        except httpx.HTTPError as exc:
            raise self._transport_error(call, exc) from exc
        return call.result(self._response(reply))

    async def _act(self, action: proto.Call[T] | Procedure[T]) -> T:
        if isinstance(action, proto.Call):
            return await self.call(action)
        return await drive_async(action, self._perform)

    async def _perform(self, request: proto.Call[Any] | Sleep | Clock) -> Any:
        if isinstance(request, Sleep):
            return await asyncio.sleep(request.seconds)
        if isinstance(request, Clock):
            return time.monotonic()
        return await self.call(request)
