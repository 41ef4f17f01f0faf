"""Read-only attributes that show what an object holds inside (standard library only).

A client exposes much of its session's state as is: ``client.gaps`` is ``client._session.gaps``.
:class:`Forwarded` says so in one line where a property would take three, and keeps the type::

    class Client:
        gaps = Forwarded[list[Gap]]("_session.gaps", "One entry per reconnect.")
"""

from __future__ import annotations

import operator
from typing import Any, Generic, NoReturn, TypeVar, overload

__all__ = ["Forwarded"]

T = TypeVar("T")


class Forwarded(Generic[T]):
    """A read-only attribute whose value is the attribute at ``path`` (dotted) of the object.

    Reading it on the class gives the descriptor itself; setting or deleting it on an instance
    raises :class:`AttributeError`, as for a property without a setter.
    """

    def __init__(self, path: str, doc: str | None = None) -> None:
        self._path = path
        self._read = operator.attrgetter(path)
        self._name = path
        self.__doc__ = doc

    def __set_name__(self, owner: type[Any], name: str) -> None:
        self._name = name

    @overload
    def __get__(self, obj: None, owner: type[Any] | None = None) -> Forwarded[T]: ...

    @overload
    def __get__(self, obj: object, owner: type[Any] | None = None) -> T: ...

    def __get__(self, obj: object, owner: type[Any] | None = None) -> Forwarded[T] | T:
        if obj is None:
            return self
        value: T = self._read(obj)
        return value

    def __set__(self, obj: object, value: NoReturn) -> NoReturn:
        raise AttributeError(f"{self._name} is read-only (it shows {self._path})")

    def __delete__(self, obj: object) -> NoReturn:
        raise AttributeError(f"{self._name} is read-only (it shows {self._path})")

    def __repr__(self) -> str:
        return f"<{type(self).__name__} {self._name} -> {self._path}>"
