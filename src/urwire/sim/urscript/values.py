"""URScript values and the operators on them.

Values are Python objects: ``int``, ``float``, ``bool``, ``str``, ``None``, lists as ``list``
(matrices are lists of lists), poses as :class:`Pose`, thread handles as :class:`ThreadHandle`.
Lists and poses behave as values, never as shared objects: the interpreter never changes a list
in place, an element assignment builds a new one.

Arithmetic follows the controller: ``/`` always gives a float (``7 / 2 == 3.5``), ``%`` takes
the sign of the dividend (C ``fmod``), ``+`` joins strings, and ``+ - * / %`` work element-wise
on lists and poses of equal length and between a list or pose and a number.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Mapping
from typing import Any, overload

from urwire.errors import InvalidValueError

POSE_MEMBERS = ("x", "y", "z", "rx", "ry", "rz")
_MEMBER_INDEX = {name: i for i, name in enumerate(POSE_MEMBERS)}


class ValueFault(InvalidValueError):
    """An operation on values that URScript does not allow; the interpreter adds the position."""


class _Coordinate:
    """One named coordinate of a :class:`Pose` (``pose.x`` is ``pose[0]``), read-only."""

    __slots__ = ("index",)

    def __init__(self, index: int) -> None:
        self.index = index

    @overload
    def __get__(self, pose: None, owner: type[Pose]) -> _Coordinate: ...
    @overload
    def __get__(self, pose: Pose, owner: type[Pose] | None = None) -> float: ...
    def __get__(self, pose: Pose | None, owner: type[Pose] | None = None) -> float | _Coordinate:
        return self if pose is None else pose[self.index]


class Pose(tuple[float, ...]):
    """``p[x, y, z, rx, ry, rz]``: a position (m) and a rotation vector (rad), six floats."""

    __slots__ = ()

    def __new__(cls, values: Iterable[float] = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0)) -> Pose:
        items = tuple(values)
        if len(items) != 6:
            raise ValueFault(f"a pose has 6 values, not {len(items)}")
        try:
            return super().__new__(cls, (_to_float(v) for v in items))
        except (TypeError, ValueError):
            raise ValueFault("a pose holds numbers only") from None

    x, y, z, rx, ry, rz = map(_Coordinate, range(6))

    def replace(self, index: int, value: float) -> Pose:
        """A copy with one coordinate changed."""
        items = list(self)
        items[index] = value
        return Pose(items)

    def __repr__(self) -> str:
        return "p[" + ", ".join(repr(v) for v in self) + "]"

    __str__ = __repr__


def _to_float(value: object) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise TypeError("not a number")
    return float(value)


class ThreadHandle:
    """What ``run name()`` gives: identifies one started thread."""

    __slots__ = ("ident", "name")

    def __init__(self, ident: int, name: str) -> None:
        self.ident = ident
        self.name = name

    def __repr__(self) -> str:
        return f"<thread {self.name} #{self.ident}>"

    __str__ = __repr__


# --- type names for messages -----------------------------------------------------------------


def a_type_name(value: object) -> str:
    """``type_name`` with its article, for error texts: "an int", "a pose"."""
    name = type_name(value)
    return f"{'an' if name[0] in 'aeiou' else 'a'} {name}"


def type_name(value: object) -> str:
    """The URScript name of a value's type, for error texts."""
    if value is None:
        return "none"
    if isinstance(value, bool):
        return "bool"
    if isinstance(value, int):
        return "int"
    if isinstance(value, float):
        return "float"
    if isinstance(value, str):
        return "string"
    if isinstance(value, Pose):
        return "pose"
    if isinstance(value, (list, tuple)):
        return "list"
    if isinstance(value, ThreadHandle):
        return "thread"
    if isinstance(value, Mapping):
        return "struct"
    return type(value).__name__


def is_number(value: object) -> bool:
    return (type(value) is int or type(value) is float) or (
        isinstance(value, (int, float)) and not isinstance(value, bool)
    )


# --- arithmetic ------------------------------------------------------------------------------

_Op = Callable[[Any, Any], Any]


def _elementwise(op: _Op, symbol: str, a: Any, b: Any) -> Any:
    a_seq = isinstance(a, (list, tuple)) and not isinstance(a, str)
    b_seq = isinstance(b, (list, tuple)) and not isinstance(b, str)
    if a_seq and b_seq:
        if len(a) != len(b):
            raise ValueFault(
                f"'{symbol}' needs lists of the same length, not {len(a)} and {len(b)}"
            )
        items = [op(x, y) for x, y in zip(a, b, strict=True)]
        return Pose(items) if isinstance(a, Pose) or isinstance(b, Pose) else items
    if a_seq and is_number(b):
        items = [op(x, b) for x in a]
        return Pose(items) if isinstance(a, Pose) else items
    if b_seq and is_number(a):
        items = [op(a, y) for y in b]
        return Pose(items) if isinstance(b, Pose) else items
    raise ValueFault(f"'{symbol}' cannot combine {type_name(a)} and {type_name(b)}")


def add(a: Any, b: Any) -> Any:
    ta = type(a)
    if (ta is int or ta is float) and (type(b) is int or type(b) is float):
        return a + b
    if ta is str and type(b) is str:
        return a + b
    return _elementwise(add, "+", a, b)


def sub(a: Any, b: Any) -> Any:
    ta = type(a)
    if (ta is int or ta is float) and (type(b) is int or type(b) is float):
        return a - b
    return _elementwise(sub, "-", a, b)


def mul(a: Any, b: Any) -> Any:
    ta = type(a)
    if (ta is int or ta is float) and (type(b) is int or type(b) is float):
        return a * b
    return _elementwise(mul, "*", a, b)


def div(a: Any, b: Any) -> Any:
    ta = type(a)
    if (ta is int or ta is float) and (type(b) is int or type(b) is float):
        if b == 0:
            raise ValueFault("division by zero")
        return a / b
    return _elementwise(div, "/", a, b)


def mod(a: Any, b: Any) -> Any:
    ta = type(a)
    tb = type(b)
    if ta is int and tb is int:
        if b == 0:
            raise ValueFault("modulo by zero")
        rest = abs(a) % abs(b)
        return -rest if a < 0 else rest
    if (ta is int or ta is float) and (tb is int or tb is float):
        if b == 0:
            raise ValueFault("modulo by zero")
        return math.fmod(a, b)
    return _elementwise(mod, "%", a, b)


def negate(a: Any) -> Any:
    ta = type(a)
    if ta is int or ta is float:
        return -a
    if isinstance(a, (list, tuple)) and not isinstance(a, str):
        items = [negate(x) for x in a]
        return Pose(items) if isinstance(a, Pose) else items
    raise ValueFault(f"'-' cannot be applied to {type_name(a)}")


def plus(a: Any) -> Any:
    if is_number(a) or (isinstance(a, (list, tuple)) and not isinstance(a, str)):
        return a
    raise ValueFault(f"'+' cannot be applied to {type_name(a)}")


# --- comparison and logic --------------------------------------------------------------------


def equal(a: Any, b: Any) -> bool:
    if isinstance(a, (list, tuple)) and isinstance(b, (list, tuple)):
        return len(a) == len(b) and all(equal(x, y) for x, y in zip(a, b, strict=True))
    if isinstance(a, bool) or isinstance(b, bool):
        return type(a) is type(b) and a == b
    if is_number(a) and is_number(b):
        return bool(a == b)
    if type(a) is type(b) or a is None or b is None:
        return bool(a == b)
    return False


def not_equal(a: Any, b: Any) -> bool:
    return not equal(a, b)


def _ordered(symbol: str, a: Any, b: Any) -> None:
    if not (is_number(a) and is_number(b)):
        raise ValueFault(f"'{symbol}' cannot compare {type_name(a)} and {type_name(b)}")


def less(a: Any, b: Any) -> bool:
    if (type(a) is int or type(a) is float) and (type(b) is int or type(b) is float):
        return bool(a < b)
    _ordered("<", a, b)
    return bool(a < b)


def less_equal(a: Any, b: Any) -> bool:
    if (type(a) is int or type(a) is float) and (type(b) is int or type(b) is float):
        return bool(a <= b)
    _ordered("<=", a, b)
    return bool(a <= b)


def greater(a: Any, b: Any) -> bool:
    if (type(a) is int or type(a) is float) and (type(b) is int or type(b) is float):
        return bool(a > b)
    _ordered(">", a, b)
    return bool(a > b)


def greater_equal(a: Any, b: Any) -> bool:
    if (type(a) is int or type(a) is float) and (type(b) is int or type(b) is float):
        return bool(a >= b)
    _ordered(">=", a, b)
    return bool(a >= b)


def truth(value: Any, what: str = "a condition") -> bool:
    """A value used as a boolean: a bool, or a number (non-zero is True)."""
    if value is True or value is False:
        return bool(value)
    if is_number(value):
        return bool(value != 0)
    raise ValueFault(f"{what} must be a boolean, not {type_name(value)}")


BINARY_OPERATORS: dict[str, _Op] = {
    "+": add,
    "-": sub,
    "*": mul,
    "/": div,
    "%": mod,
    "==": equal,
    "!=": not_equal,
    "<": less,
    "<=": less_equal,
    ">": greater,
    ">=": greater_equal,
}


# --- indexing and members --------------------------------------------------------------------


def _position(index: Any, size: int) -> int:
    if isinstance(index, bool):
        raise ValueFault("an index must be an integer, not bool")
    if isinstance(index, float):
        if not index.is_integer():
            raise ValueFault(f"an index must be an integer, not {index!r}")
        index = int(index)
    if not isinstance(index, int):
        raise ValueFault(f"an index must be an integer, not {type_name(index)}")
    if not 0 <= index < size:
        raise ValueFault(f"index {index} is out of range (length {size})")
    return index


def _sequence(value: Any) -> list[Any] | tuple[Any, ...]:
    if isinstance(value, (list, tuple)) and not isinstance(value, str):
        return value
    raise ValueFault(f"{a_type_name(value)} cannot be indexed")


def get_item(container: Any, index: Any) -> Any:
    """``container[index]`` for a list or pose (0-based)."""
    seq = _sequence(container)
    return seq[_position(index, len(seq))]


def set_item(container: Any, index: Any, value: Any) -> Any:
    """A copy of the list or pose with one element replaced."""
    seq = _sequence(container)
    at = _position(index, len(seq))
    if isinstance(seq, Pose):
        if not is_number(value):
            raise ValueFault(f"a pose holds numbers, not {type_name(value)}")
        return seq.replace(at, value)
    items = list(seq)
    items[at] = value
    return items


def get_member(container: Any, name: str) -> Any:
    """``container.name``: a pose coordinate (``x`` ... ``rz``) or a struct member."""
    if isinstance(container, Pose):
        at = _MEMBER_INDEX.get(name)
        if at is None:
            raise ValueFault(f"a pose has no member {name!r} (it has {', '.join(POSE_MEMBERS)})")
        return container[at]
    if isinstance(container, Mapping):
        if name not in container:
            raise ValueFault(f"the struct has no member {name!r}")
        return container[name]
    raise ValueFault(f"{a_type_name(container)} has no members")


def set_member(container: Any, name: str, value: Any) -> Any:
    """A copy of the pose or struct with one member replaced."""
    if isinstance(container, Pose):
        at = _MEMBER_INDEX.get(name)
        if at is None:
            raise ValueFault(f"a pose has no member {name!r}")
        if not is_number(value):
            raise ValueFault(f"a pose holds numbers, not {type_name(value)}")
        return container.replace(at, value)
    if isinstance(container, Mapping):
        if name not in container:
            raise ValueFault(f"the struct has no member {name!r}")
        changed = dict(container)
        changed[name] = value
        return changed
    raise ValueFault(f"{a_type_name(container)} has no members")


def make_pose(values: Iterable[Any]) -> Pose:
    """The one pose constructor: ``p[...]`` from evaluated items, or a builtin's six numbers.

    Raises :class:`ValueFault` naming the problem for a wrong count or a value that is not a
    number (bools and strings included).
    """
    items = list(values)
    if len(items) != 6:
        raise ValueFault(f"a pose has 6 values, not {len(items)}")
    for item in items:
        if not is_number(item):
            raise ValueFault(f"a pose holds numbers, not {type_name(item)}")
    return Pose(items)
