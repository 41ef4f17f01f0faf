"""``Linked``: what a client that holds one link (a socket, an asyncio transport or an HTTP
client) knows of it without any I/O: whether it holds it, and how to let it go."""

from __future__ import annotations

from typing import Generic, TypeVar

__all__ = ["Linked"]

L = TypeVar("L")


class Linked(Generic[L]):
    """``connected`` while ``_link`` (set by the client's ``connect()``) is held."""

    _link: L | None = None

    @property
    def connected(self) -> bool:
        return self._link is not None

    def _unlink(self) -> L | None:
        """The link, forgotten by the client (``close()`` closes it)."""
        link, self._link = self._link, None
        return link
