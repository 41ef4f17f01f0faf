"""``RobotAPIClient``: the PolyScope X Robot API over HTTP, blocking (httpx)."""

from __future__ import annotations

import time
from typing import Any, TypeVar

import httpx

from urwire.connection import ConnectOnEnter
from urwire.errors import NotConnectedError
from urwire.link import Linked
from urwire.procedure import Clock, Sleep, drive
from urwire.robot_api import protocol as proto
from urwire.robot_api._base import Procedure, RobotAPIMethods
from urwire.twin import Blocking

T = TypeVar("T")

__all__ = ["RobotAPIClient"]


class RobotAPIClient(RobotAPIMethods, Linked[httpx.Client], Blocking, ConnectOnEnter):
    """A PolyScope X controller's Robot API (port 80), one HTTP request per call.

    ``connect()`` reads ``/openapi.json`` for the API version; every call then checks that the
    controller's version has its endpoint. A refusal raises :class:`urwire.RobotAPIError`
    with the controller's reason (for example that remote control is required).

    >>> with RobotAPIClient("192.168.1.10") as api:        # doctest: +SKIP
    ...     api.power_on(wait=True)
    ...     api.brake_release(wait=True)
    ...     api.load("pick", wait=True)
    ...     api.play(wait=True)
    """

    def connect(self) -> None:
        if self._link is not None:
            return
        self._link = httpx.Client(**self._http_options())
        try:
            self.api_version = self.call(proto.get_openapi())
        except BaseException:
            self.close()
            raise

    def close(self) -> None:
        http = self._unlink()
        if http is not None:
            http.close()

    def call(self, call: proto.Call[T]) -> T:
        """Run one :class:`~urwire.robot_api.protocol.Call` and return its value."""
        if self._link is None:
            raise NotConnectedError(f"{self._where()}: not connected (call connect() first)")
        method, path, body, headers = self._prepare(call)
        try:
            reply = self._link.request(method, path, content=body or None, headers=headers)
        except httpx.HTTPError as exc:
            raise self._transport_error(call, exc) from exc
        return call.result(self._response(reply))

    def _act(self, action: proto.Call[T] | Procedure[T]) -> T:
        if isinstance(action, proto.Call):
            return self.call(action)
        return drive(action, self._perform)

    def _perform(self, request: proto.Call[Any] | Sleep | Clock) -> Any:
        if isinstance(request, Sleep):
            return time.sleep(request.seconds)
        if isinstance(request, Clock):
            return time.monotonic()
        return self.call(request)
