"""The expression half of the URScript compiler: names, operators, lists, poses and calls.

:class:`ExpressionCompiler` is the base of :class:`urwire.sim.urscript.compiler.Compiler`,
which adds the whole program, statements and stores.
"""

from __future__ import annotations

import operator
import types
from collections.abc import Callable, Generator, Sequence
from typing import TYPE_CHECKING, Any

from urwire.sim.urscript import ast
from urwire.sim.urscript.builtin_contract import BuiltinLike, CallScope, is_required
from urwire.sim.urscript.compiled import (
    Compiled,
    KillSelf,
    Return,
    apply,
    apply_gen,
    condition,
    fault_at,
    gather,
    generator_of,
    operate,
)
from urwire.sim.urscript.errors import URScriptRuntimeError, URScriptSyntaxError
from urwire.sim.urscript.values import (
    BINARY_OPERATORS,
    ValueFault,
    get_item,
    get_member,
    make_pose,
    negate,
    plus,
)

if TYPE_CHECKING:
    from urwire.sim.urscript.compiled import FunctionInfo, Loc, Runtime

__all__ = ["ExpressionCompiler"]


class ExpressionCompiler:
    """Compiles expressions to closures bound to one interpreter's globals and state."""

    def __init__(self, interp: Runtime, program: ast.Program, globals_: Loc) -> None:
        self.interp = interp
        self.program = program
        self.g = globals_
        self.state = interp._state
        self.builtins = interp.builtins
        self.functions: dict[str, FunctionInfo] = {}
        self.local_names: frozenset[str] = frozenset()
        self.global_names: frozenset[str] = frozenset()
        self.program_level = True

    def _resolve(self, name: str) -> FunctionInfo | None:
        return self.functions.get(name)

    def is_global(self, name: str) -> bool:
        return self.program_level or name not in self.local_names

    # -- expressions ------------------------------------------------------------------------

    def expr(self, node: ast.Expr) -> Compiled:
        method = getattr(self, "expr_" + type(node).__name__)
        code: Compiled = method(node)
        return code

    def expr_Constant(self, node: ast.Constant) -> Compiled:
        value = node.value
        return Compiled(lambda loc: value, False)

    def _items(self, items: Sequence[ast.Expr]) -> tuple[list[Compiled], bool]:
        codes = [self.expr(item) for item in items]
        return codes, any(c.gen for c in codes)

    def expr_ListExpr(self, node: ast.ListExpr) -> Compiled:
        codes, any_gen = self._items(node.items)
        if all(isinstance(item, ast.Constant) for item in node.items):
            constant = [item.value for item in node.items if isinstance(item, ast.Constant)]
            return Compiled(lambda loc: list(constant), False)
        if not any_gen:
            fns = tuple(c.fn for c in codes)
            return Compiled(lambda loc: [fn(loc) for fn in fns], False)
        return apply_gen(codes, lambda *items: list(items), node)

    def expr_PoseExpr(self, node: ast.PoseExpr) -> Compiled:
        if len(node.items) != 6:
            raise URScriptSyntaxError(
                f"a pose has 6 values, not {len(node.items)}", node.line, node.column
            )
        codes, any_gen = self._items(node.items)
        if all(isinstance(i, ast.Constant) for i in node.items):
            try:
                pose = make_pose([i.value for i in node.items if isinstance(i, ast.Constant)])
            except ValueFault as exc:
                raise URScriptSyntaxError(str(exc), node.line, node.column) from None
            return Compiled(lambda loc: pose, False)
        if not any_gen:
            fns = tuple(c.fn for c in codes)

            def build_pose(loc: Loc) -> Any:
                try:
                    return make_pose([fn(loc) for fn in fns])
                except ValueFault as exc:
                    raise fault_at(exc, node) from None

            return Compiled(build_pose, False)
        return apply_gen(codes, lambda *items: make_pose(items), node)

    def expr_Name(self, node: ast.Name) -> Compiled:
        name = node.id
        line, column = node.line, node.column

        def read(scope: Loc, _loc: Loc | None = None) -> Any:
            try:
                return scope[name]
            except KeyError:
                error = f"variable {name!r} is not initialized"
                raise URScriptRuntimeError(error, line, column) from None

        if self.is_global(name):  # bound to the globals, it ignores the locals it is called with
            return Compiled(types.MethodType(read, self.g), False)
        return Compiled(read, False)

    def expr_Index(self, node: ast.Index) -> Compiled:
        container = self.expr(node.target)
        index = self.expr(node.index)
        if node.second is not None:  # a matrix element: its row, then the element
            row = apply((container, index), get_item, node)
            return apply((row, self.expr(node.second)), get_item, node)
        if container.gen or index.gen:
            return apply_gen((container, index), get_item, node)
        get_seq, get_at = container.fn, index.fn

        def index1(loc: Loc) -> Any:
            seq = get_seq(loc)
            at = get_at(loc)
            if type(seq) is list and type(at) is int and 0 <= at < len(seq):
                return seq[at]
            return operate(get_item, seq, at, node)

        return Compiled(index1, False)

    def expr_Member(self, node: ast.Member) -> Compiled:
        container = self.expr(node.target)
        name = node.name
        if container.gen:
            return apply_gen((container,), lambda value: get_member(value, name), node)
        fn = container.fn

        def member(loc: Loc) -> Any:
            try:
                return get_member(fn(loc), name)
            except ValueFault as exc:
                raise fault_at(exc, node) from None

        return Compiled(member, False)

    def expr_Unary(self, node: ast.Unary) -> Compiled:
        operand = self.expr(node.operand)
        op: Callable[[Any], Any]
        if node.op == "not":
            operand_node = node.operand

            def op(value: Any) -> Any:
                return not condition(value, operand_node)

        elif node.op == "-":
            op = negate
        else:
            op = plus
        return apply((operand,), op, node)

    def expr_Binary(self, node: ast.Binary) -> Compiled:
        left = self.expr(node.left)
        right = self.expr(node.right)
        op = BINARY_OPERATORS[node.op]
        fast = _FAST_NUMERIC.get(node.op)
        if fast is None or left.gen or right.gen:
            return apply((left, right), op, node)
        lf, rf = left.fn, right.fn

        def numeric(loc: Loc) -> Any:  # numbers skip the value model's type dispatch
            a = lf(loc)
            b = rf(loc)
            ta, tb = type(a), type(b)
            if (ta is int or ta is float) and (tb is int or tb is float):
                return fast(a, b)
            return operate(op, a, b, node)

        return Compiled(numeric, False)

    def expr_Logical(self, node: ast.Logical) -> Compiled:
        left = self.expr(node.left)
        right = self.expr(node.right)
        left_node, right_node = node.left, node.right
        kind = node.op
        if left.gen or right.gen:
            l_g, r_g = generator_of(left), generator_of(right)

            def logical_gen(loc: Loc) -> Generator[Any, None, Any]:
                a = condition((yield from l_g(loc)), left_node)
                if kind == "and" and not a:
                    return False
                if kind == "or" and a:
                    return True
                b = condition((yield from r_g(loc)), right_node)
                return (a != b) if kind == "xor" else b

            return Compiled(logical_gen, True)
        lf, rf = left.fn, right.fn
        if kind == "and":

            def logical_and(loc: Loc) -> Any:
                a = lf(loc)
                if a is False or (a is not True and not condition(a, left_node)):
                    return False
                b = rf(loc)
                return b if b is True or b is False else condition(b, right_node)

            return Compiled(logical_and, False)
        if kind == "or":

            def logical_or(loc: Loc) -> Any:
                a = lf(loc)
                if a is True or (a is not False and condition(a, left_node)):
                    return True
                b = rf(loc)
                return b if b is True or b is False else condition(b, right_node)

            return Compiled(logical_or, False)

        def logical_xor(loc: Loc) -> Any:
            return condition(lf(loc), left_node) != condition(rf(loc), right_node)

        return Compiled(logical_xor, False)

    def expr_Run(self, node: ast.Run) -> Compiled:
        function = self._resolve(node.name)
        if function is None or function.node.kind != "thread":
            what = "a function, not a thread" if function is not None else "not a thread"
            raise URScriptSyntaxError(f"{node.name!r} is {what}", node.line, node.column)
        spawn = self.interp._spawn
        return Compiled(lambda loc: spawn(function), False)

    def expr_Call(self, node: ast.Call) -> Compiled:
        function = self._resolve(node.name)
        if function is not None:
            if function.node.kind == "thread":
                raise URScriptSyntaxError(
                    f"{node.name!r} is a thread: start it with 'run {node.name}()'",
                    node.line,
                    node.column,
                )
            return self.call_function(node, function)
        builtin = self.builtins.get(node.name)
        if builtin is None:
            if self.interp.strict:
                raise URScriptSyntaxError(f"unknown function {node.name!r}", node.line, node.column)
            name = node.name
            line, column = node.line, node.column

            def unknown(loc: Loc) -> Any:
                raise URScriptRuntimeError(f"unknown function {name!r}", line, column)

            return Compiled(unknown, False)
        return self.call_builtin(node, builtin)

    def _arguments(
        self, node: ast.Call, params: Sequence[tuple[str, bool]]
    ) -> tuple[list[Compiled], list[int]]:
        """Argument codes in written order, and per parameter its argument index (-1: default)."""
        names = [name for name, _ in params]
        if len(node.args) > len(params):
            raise URScriptSyntaxError(
                f"{node.name}() takes {len(params)} argument{'s' if len(params) != 1 else ''}, "
                f"not {len(node.args)}",
                node.line,
                node.column,
            )
        plan = [-1] * len(params)
        for i in range(len(node.args)):
            plan[i] = i
        for k, keyword in enumerate(node.keywords):
            if keyword.name not in names:
                raise URScriptSyntaxError(
                    f"{node.name}() has no parameter {keyword.name!r}",
                    keyword.line,
                    keyword.column,
                )
            at = names.index(keyword.name)
            if plan[at] != -1:
                raise URScriptSyntaxError(
                    f"{node.name}() got {keyword.name!r} twice", keyword.line, keyword.column
                )
            plan[at] = len(node.args) + k
        for at, (name, required) in enumerate(params):
            if plan[at] == -1 and required:
                raise URScriptSyntaxError(
                    f"{node.name}() is missing the argument {name!r}", node.line, node.column
                )
        codes = [self.expr(a) for a in node.args] + [self.expr(k.value) for k in node.keywords]
        return codes, plan

    def call_builtin(self, node: ast.Call, builtin: BuiltinLike) -> Compiled:
        params = list(builtin.params)
        codes, plan = self._arguments(node, [(p.name, is_required(p)) for p in params])
        defaults = [p.default for p in params]
        func = builtin.func
        ctx = self.interp.context
        state = self.state
        name = node.name
        line, column = node.line, node.column
        blocking = builtin.blocking
        simple = plan == list(range(len(codes)))  # positional, in order
        tail = tuple(defaults[len(codes) :]) if simple else ()
        order = tuple(plan)
        default_values = tuple(defaults)

        def bind(values: list[Any]) -> list[Any]:
            if simple:
                if tail:
                    values.extend(tail)
                return values
            return [values[i] if i >= 0 else default_values[p] for p, i in enumerate(order)]

        def failed(exc: Exception) -> URScriptRuntimeError:
            if isinstance(exc, URScriptRuntimeError):
                return exc.at(line, column)
            if isinstance(exc, ValueFault):
                return URScriptRuntimeError(str(exc), line, column)
            text = str(exc)
            prefixed = text if text.startswith(f"{name}:") else f"{name}: {text}"
            return URScriptRuntimeError(prefixed, line, column)

        fns = tuple(c.fn for c in codes)
        scoped = getattr(builtin, "scoped", False)
        if simple and not (
            scoped or blocking or tail or len(fns) != 1 or any(c.gen for c in codes)
        ):
            only = fns[0]

            def call_one(loc: Loc) -> Any:  # the common case, one call less per call
                try:
                    result = func(ctx, only(loc))
                except Exception as exc:
                    raise failed(exc) from exc
                if state.aborted:
                    raise KillSelf()
                return result

            return Compiled(call_one, False)
        interp = self.interp

        def invoke(loc: Loc, values: list[Any]) -> Any:
            if scoped:
                return func(ctx, CallScope(interp, loc), *bind(values))
            return func(ctx, *bind(values))

        if blocking or any(c.gen for c in codes):
            return self._call_gen(invoke, codes, failed, blocking)

        def call(loc: Loc) -> Any:
            values = [fn(loc) for fn in fns]
            try:  # invoke() inlined: this is the path of most calls with several arguments
                if scoped:
                    result = func(ctx, CallScope(interp, loc), *bind(values))
                else:
                    result = func(ctx, *bind(values))
            except Exception as exc:
                raise failed(exc) from exc
            if state.aborted:
                raise KillSelf()
            return result

        return Compiled(call, False)

    def _call_gen(
        self,
        invoke: Callable[[Loc, list[Any]], Any],
        codes: list[Compiled],
        failed: Callable[[Exception], URScriptRuntimeError],
        blocking: bool,
    ) -> Compiled:
        """A builtin's call that consumes time: it blocks, or one of its arguments does."""
        state = self.state
        arg_gens = tuple(generator_of(c) for c in codes)

        def call_gen(loc: Loc) -> Generator[Any, None, Any]:
            values = yield from gather(arg_gens, loc)
            try:
                result = invoke(loc, values)
                if blocking and isinstance(result, types.GeneratorType):
                    result = yield from result
            except Exception as exc:
                raise failed(exc) from exc
            if state.aborted:
                raise KillSelf()
            return result

        return Compiled(call_gen, True)

    def call_function(self, node: ast.Call, function: FunctionInfo) -> Compiled:
        fdef = function.node
        codes, plan = self._arguments(node, [(p.name, p.default is None) for p in fdef.params])
        names = tuple(p.name for p in fdef.params)
        order = tuple(plan)
        state = self.state
        max_depth = self.interp.max_call_depth
        line, column = node.line, node.column
        fname = fdef.name

        def bind(values: list[Any]) -> Loc:
            call_loc: Loc = {}
            defaults = function.defaults
            for p, i in enumerate(order):
                if i >= 0:
                    call_loc[names[p]] = values[i]
                else:
                    default = defaults[p]
                    assert default is not None
                    call_loc[names[p]] = default(call_loc)
            return call_loc

        def enter() -> None:
            state.depth += 1
            state.left -= 1
            if state.depth > max_depth or state.left < 0:
                state.depth -= 1
                if state.left < 0:
                    raise URScriptRuntimeError("infinite loop detected", line, column)
                raise URScriptRuntimeError(
                    f"{fname}(): function calls nested more than {max_depth} deep", line, column
                )

        fns = tuple(c.fn for c in codes)

        def call(loc: Loc, bound: Loc | None = None) -> Any:
            """The call of a body that does not consume time; the waiting path passes the
            arguments it evaluated, bound (``bound``)."""
            call_loc = bind([fn(loc) for fn in fns]) if bound is None else bound
            caller_pos = state.pos
            enter()
            try:
                body = function.code
                assert body is not None
                result = body(call_loc)
            finally:
                state.depth -= 1
                state.pos = caller_pos
            return result.value if type(result) is Return else None

        if function.may_yield or any(c.gen for c in codes):
            arg_gens = tuple(generator_of(c) for c in codes)

            def call_gen(loc: Loc) -> Generator[Any, None, Any]:
                call_loc = bind((yield from gather(arg_gens, loc)))
                if not function.gen:
                    return call(loc, call_loc)
                caller_pos = state.pos
                enter()
                try:
                    body = function.code
                    assert body is not None
                    result = yield from body(call_loc)
                finally:
                    state.depth -= 1
                    state.pos = caller_pos
                return result.value if type(result) is Return else None

            return Compiled(call_gen, True)
        return Compiled(call, False)


_FAST_NUMERIC: dict[str, Callable[[Any, Any], Any]] = {
    "+": operator.add,
    "-": operator.sub,
    "*": operator.mul,
    "<": operator.lt,
    ">": operator.gt,
    "<=": operator.le,
    ">=": operator.ge,
    "==": operator.eq,
    "!=": operator.ne,
}
