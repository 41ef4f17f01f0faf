"""What compiled URScript code and the scheduler that runs it share.

The compiler (:mod:`urwire.sim.urscript.compiler`) turns statements into :class:`Compiled`
closures over a :class:`RunState`; the interpreter (:mod:`urwire.sim.urscript.interpreter`)
resumes each :class:`ScriptThread` and reads that state back. :class:`Runtime` is what the
compiled code calls on the interpreter.
"""

from __future__ import annotations

from collections.abc import Callable, Generator, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, NamedTuple, Protocol

from urwire.sim.urscript import ast
from urwire.sim.urscript.builtin_contract import BuiltinLike
from urwire.sim.urscript.errors import URScriptRuntimeError
from urwire.sim.urscript.values import ThreadHandle, ValueFault, truth

Loc = dict[str, Any]
Code = Callable[[Loc], Any]


class _Signal:
    __slots__ = ("name",)

    def __init__(self, name: str) -> None:
        self.name = name


BREAK = _Signal("break")
CONTINUE = _Signal("continue")


class Return:
    __slots__ = ("value",)

    def __init__(self, value: Any) -> None:
        self.value = value


RETURN_NONE = Return(None)


class Halt(BaseException):
    """``halt``: the program ends (not an error)."""


class KillSelf(BaseException):
    """The running thread was killed (by itself or by killing an ancestor)."""


# --- run-time state --------------------------------------------------------------------------


class ScriptThread:
    __slots__ = (
        "blocked_on",
        "children",
        "critical",
        "depth",
        "done",
        "gen",
        "handle",
        "ident",
        "name",
        "parent",
        "pos",
        "yielded",
    )

    def __init__(
        self, ident: int, name: str, gen: Generator[Any, None, Any], parent: ScriptThread | None
    ) -> None:
        self.ident = ident
        self.name = name
        self.gen = gen
        self.parent = parent
        self.children: list[ScriptThread] = []
        self.done = False
        self.yielded = False
        self.blocked_on: ScriptThread | None = None
        self.critical = 0
        self.pos: tuple[int, int] = (0, 0)
        self.depth = 0
        self.handle = ThreadHandle(ident, name)


class RunState:
    """What the compiled code shares with the scheduler while one thread runs."""

    __slots__ = ("aborted", "depth", "left", "pos", "thread")

    def __init__(self) -> None:
        self.aborted = False  # the program was stopped while a thread ran (by a builtin)
        self.left = 0
        self.pos: tuple[int, int] = (0, 0)
        self.thread: ScriptThread | None = None
        self.depth = 0


class Compiled(NamedTuple):
    """Compiled code: ``fn(loc)``; a generator function when ``gen`` is True."""

    fn: Code
    gen: bool


def as_generator(fn: Code) -> Code:
    def wrapped(loc: Loc) -> Generator[Any, None, Any]:
        yield from ()
        return fn(loc)

    return wrapped


def generator_of(code: Compiled) -> Code:
    return code.fn if code.gen else as_generator(code.fn)


def fault_at(exc: ValueFault, node: ast.Node) -> URScriptRuntimeError:
    return URScriptRuntimeError(str(exc), node.line, node.column)


def gather(gens: Sequence[Code], loc: Loc) -> Generator[Any, None, list[Any]]:
    """The values of ``gens`` (generator functions) at ``loc``, in order."""
    values = []
    for value_of in gens:
        values.append((yield from value_of(loc)))
    return values


def apply_gen(codes: Sequence[Compiled], op: Callable[..., Any], node: ast.Node) -> Compiled:
    """``op`` of the codes' values where some of them consume time (the compilers' slow path).

    The values in order, then ``op``; a :class:`ValueFault` from ``op`` is reported at ``node``.
    """
    gens = tuple(generator_of(c) for c in codes)

    def apply_waiting(loc: Loc) -> Generator[Any, None, Any]:
        values = yield from gather(gens, loc)
        try:
            return op(*values)
        except ValueFault as exc:
            raise fault_at(exc, node) from None

    return Compiled(apply_waiting, True)


def apply(codes: Sequence[Compiled], op: Callable[..., Any], node: ast.Node) -> Compiled:
    """``op`` of the codes' values; a :class:`ValueFault` from ``op`` is reported at ``node``.

    ``codes`` are one or two operands; where none of them consumes time (the fast path of
    operators and lookups) this is one plain closure, else :func:`apply_gen`.
    """
    if any(c.gen for c in codes):
        return apply_gen(codes, op, node)
    if len(codes) == 1:
        only = codes[0].fn

        def apply_one(loc: Loc) -> Any:
            try:
                return op(only(loc))
            except ValueFault as exc:
                raise fault_at(exc, node) from None

        return Compiled(apply_one, False)
    first, second = (c.fn for c in codes)

    def apply_two(loc: Loc) -> Any:
        try:
            return op(first(loc), second(loc))
        except ValueFault as exc:
            raise fault_at(exc, node) from None

    return Compiled(apply_two, False)


def condition(value: Any, node: ast.Node) -> bool:
    try:
        return truth(value)
    except ValueFault as exc:
        raise fault_at(exc, node) from None


def operate(op: Callable[[Any, Any], Any], a: Any, b: Any, node: ast.Node) -> Any:
    """``op(a, b)``, a :class:`ValueFault` reported at ``node``: the general case of a closure
    that handles the common operand types itself."""
    try:
        return op(a, b)
    except ValueFault as exc:
        raise fault_at(exc, node) from None


# --- what the compiler learns about each function ------------------------------------------


@dataclass
class FunctionInfo:
    node: ast.FunctionDef
    locals: frozenset[str] = frozenset()
    may_yield: bool = False
    calls: set[str] = field(default_factory=set)
    code: Code | None = None  # filled in after every function is known (recursion)
    gen: bool = False
    defaults: tuple[Code | None, ...] = ()


class Runtime(Protocol):
    """The interpreter as the compiled code sees it (its package-private operations)."""

    builtins: Mapping[str, BuiltinLike]
    context: Any
    constants: dict[str, Any]
    max_call_depth: int
    strict: bool
    _state: RunState
    _globals: Loc  # the running program's globals
    _functions: list[FunctionInfo]  # the loaded program's functions

    def _spawn(self, function: FunctionInfo) -> ThreadHandle: ...

    def _thread_of(self, handle: Any) -> ScriptThread | None: ...

    def _kill(self, handle: Any) -> None: ...

    def _enter_critical(self) -> None: ...

    def _exit_critical(self) -> None: ...

    def _set_label(self, number: int | float, text: str) -> None: ...
