"""The URScript compiler: a syntax tree becomes closures, checked the way the controller does.

Static analysis first decides, for the whole program, which names are global and which
functions can consume physical time (call a blocking builtin, ``join``, or a function that
can); such code becomes generator functions, everything else plain functions. A ``yield`` in
the compiled code means "this thread has used up the current control step".
"""

from __future__ import annotations

from collections.abc import Generator, Sequence
from typing import Any

from urwire.sim.step_gate import checkpoint
from urwire.sim.urscript import ast
from urwire.sim.urscript.compile_cache import CheckedFunction, CheckedProgram, checked_programs
from urwire.sim.urscript.compiled import (
    BREAK,
    CONTINUE,
    RETURN_NONE,
    Code,
    Compiled,
    FunctionInfo,
    Halt,
    Loc,
    Return,
    Runtime,
    apply_gen,
    condition,
    fault_at,
    generator_of,
)
from urwire.sim.urscript.compiler_expressions import ExpressionCompiler
from urwire.sim.urscript.errors import URScriptRuntimeError, URScriptSyntaxError
from urwire.sim.urscript.values import ValueFault, get_item, set_item, set_member

__all__ = ["SECONDARY_PROGRAM_ERROR", "Compiler"]

# The RUNTIME_EXCEPTION text's prefix when a secondary program is refused before it starts.
SECONDARY_PROGRAM_ERROR = "compile_error_secondary_program"


def _own_nodes(body: Sequence[ast.Stmt]) -> list[ast.Node]:
    """Every node of a body, not descending into nested function definitions."""
    found: list[ast.Node] = []
    stack: list[ast.Node] = list(reversed(body))
    while stack:
        node = stack.pop()
        found.append(node)
        if isinstance(node, ast.FunctionDef):
            continue
        stack.extend(reversed(list(node.children())))
        if not len(found) & 255:
            checkpoint()
    return found


def _all_functions(body: Sequence[ast.Stmt]) -> list[ast.FunctionDef]:
    """Every function definition in ``body``, nested ones included, in source order."""
    found: list[ast.FunctionDef] = []
    stack: list[ast.Node] = list(reversed(body))
    while stack:  # a stack, not recursive generators: large programs have many nodes
        node = stack.pop()
        if isinstance(node, ast.FunctionDef):
            found.append(node)
        stack.extend(reversed(list(node.children())))
    return found


def _collect(
    body: Sequence[ast.Stmt],
) -> tuple[list[ast.Node], dict[int, list[ast.Node]], list[ast.FunctionDef]]:
    """One walk of ``body``: its own nodes, each function's own nodes (by the id of its
    definition) and every function definition, nested ones included, in source order."""
    child_nodes = ast.child_nodes
    function_def = ast.FunctionDef
    top: list[ast.Node] = []
    own: dict[int, list[ast.Node]] = {}
    definitions: list[ast.FunctionDef] = []
    stack: list[tuple[ast.Node, list[ast.Node]]] = [(node, top) for node in reversed(body)]
    count = 0
    while stack:
        node, into = stack.pop()
        into.append(node)
        count += 1
        if not count & 255:
            checkpoint()  # a large program is analysed beside the control clock: give it way
        if type(node) is function_def:  # its body is its own; parameter defaults are no one's
            definitions.append(node)
            children: list[ast.Node] = list(node.body)
            into = own[id(node)] = []
        else:
            children = child_nodes(node)
        stack.extend((child, into) for child in reversed(children))
    return top, own, definitions


def _assigned_names(nodes: Sequence[ast.Node]) -> set[str]:
    names: set[str] = set()
    for node in nodes:
        if isinstance(node, ast.Assign) and isinstance(node.target, ast.Name):
            names.add(node.target.id)
        elif isinstance(node, ast.Declare):
            names.add(node.name)
    return names


def _weight(body: Sequence[ast.Stmt]) -> int:
    """Roughly the statements one pass through ``body`` executes (inner loops count once)."""
    total = 0
    for stmt in body:
        if isinstance(stmt, ast.FunctionDef):
            continue
        total += 1
        if isinstance(stmt, ast.If):
            branches = [b.body for b in stmt.branches] + [stmt.orelse]
            total += max(_weight(branch) for branch in branches)
    return total


class Compiler(ExpressionCompiler):
    """Turns a syntax tree into closures bound to one interpreter's globals and state."""

    def __init__(self, interp: Runtime, program: ast.Program, globals_: Loc) -> None:
        super().__init__(interp, program, globals_)
        self._own: dict[int, list[ast.Node]] = {}

    def _own_nodes(self, function: FunctionInfo) -> list[ast.Node]:
        """:func:`_own_nodes` of a function's body, walked once per compile."""
        key = id(function.node)
        found = self._own.get(key)
        if found is None:
            found = self._own[key] = _own_nodes(function.node.body)
        return found

    # -- whole program ----------------------------------------------------------------------

    def compile(self) -> tuple[Code, Loc]:
        """The program's main code and the globals dict its closures use.

        A program that compiled before (the same syntax tree, builtins and constants: see
        :mod:`~urwire.sim.urscript.compile_cache`) skips the analysis, and its function bodies
        compile when first called; a new one is analysed and compiled whole, so that any error
        is reported before it runs.
        """
        program = self.program
        main = program.main
        body: tuple[ast.Stmt, ...] = main.body if main is not None else program.body
        interp = self.interp
        signature = checked_programs.signature(interp.builtins, interp.constants, interp.strict)
        checked = checked_programs.get(program, signature)
        if checked is None:
            self._analyse(body)
        else:
            self.global_names = checked.global_names
            for known in checked.functions:
                self.functions[known.node.name] = FunctionInfo(
                    known.node, known.locals, known.may_yield, set(known.calls), gen=known.gen
                )
        for function in self.functions.values():
            checkpoint()
            function.defaults = tuple(
                self.global_expr(p.default) if p.default is not None else None
                for p in function.node.params
            )
            if checked is None:
                function.gen = function.may_yield
                function.code = self._body(function)
            else:
                function.code = self._first_call(function)
        self.program_level = True
        self.local_names = frozenset()
        if main is not None and main.params:
            raise URScriptSyntaxError(
                f"the program {main.name!r} cannot take parameters", main.line, main.column
            )
        code = self.block(body)
        if checked is None:
            checked_programs.put(self._checked(signature))
        return generator_of(code), self.g

    def _analyse(self, body: tuple[ast.Stmt, ...]) -> None:
        """Find the functions, decide every name's scope and which functions can wait."""
        program = self.program
        program_nodes, self._own, definitions = _collect(body)
        if program.main is not None:  # other top-level blocks of a multi-def text are visible too
            for extra in program.body[1:]:
                if isinstance(extra, ast.FunctionDef):
                    _, own, more = _collect((extra,))
                    self._own.update(own)
                    definitions.extend(more)
        for node in definitions:
            if node.kind == "sec":
                raise URScriptSyntaxError(
                    "a secondary program ('sec') cannot be nested", node.line, node.column
                )
            self.functions[node.name] = FunctionInfo(node)
        global_names = _assigned_names(program_nodes) | set(self.interp.constants)
        for function in self.functions.values():
            for inner in self._own_nodes(function):
                if isinstance(inner, ast.Declare) and inner.scope == "global":
                    global_names.add(inner.name)
        self.global_names = frozenset(global_names)
        for function in self.functions.values():
            checkpoint()
            self._scope(function)
        self._yield_analysis()
        if program.secondary:
            self._check_secondary(body)

    def _body(self, function: FunctionInfo) -> Code:
        """Compile a function's body now (``function.gen`` tells its call sites what it is)."""
        self.program_level = False
        self.local_names = function.locals
        code = self.block(function.node.body)
        if code.gen and not function.may_yield:  # call sites assumed it never waits
            raise AssertionError(f"yield analysis missed {function.node.name}")
        function.gen = code.gen
        return code.fn

    def _first_call(self, function: FunctionInfo) -> Code:
        """A body that compiles itself on its first call, then stands aside for the real one."""
        gen = function.gen

        def compile_body() -> Code:
            code = self._body(function)
            if function.gen != gen:
                raise AssertionError(f"{function.node.name} compiled differently than before")
            function.code = code
            return code

        if gen:

            def first_call_gen(loc: Loc) -> Generator[Any, None, Any]:
                return (yield from compile_body()(loc))

            return first_call_gen

        def first_call(loc: Loc) -> Any:
            return compile_body()(loc)

        return first_call

    def _checked(self, signature: tuple[Any, ...]) -> CheckedProgram:
        interp = self.interp
        return CheckedProgram(
            self.program,
            interp.builtins,
            signature,
            self.global_names,
            tuple(
                CheckedFunction(f.node, f.locals, f.may_yield, frozenset(f.calls), f.gen)
                for f in self.functions.values()
            ),
        )

    def _scope(self, function: FunctionInfo) -> None:
        node = function.node
        own = self._own_nodes(function)
        params = {p.name for p in node.params}
        declared_local = {n.name for n in own if isinstance(n, ast.Declare) and n.scope == "local"}
        declared_global = {
            n.name for n in own if isinstance(n, ast.Declare) and n.scope == "global"
        }
        clash = declared_local & declared_global
        if clash:
            name = sorted(clash)[0]
            decl = next(n for n in own if isinstance(n, ast.Declare) and n.name == name)
            raise URScriptSyntaxError(
                f"{name!r} is declared both global and local", decl.line, decl.column
            )
        assigned = {
            n.target.id for n in own if isinstance(n, ast.Assign) and isinstance(n.target, ast.Name)
        }
        free = {n for n in assigned if n not in self.global_names and n not in declared_global}
        function.locals = frozenset(params | declared_local | free)

    def _yield_analysis(self) -> None:
        direct: dict[str, bool] = {}
        for name, function in self.functions.items():
            checkpoint()
            yields = False
            for node in self._own_nodes(function):
                if isinstance(node, ast.Join):
                    yields = True
                elif isinstance(node, ast.Call):
                    if node.name in self.functions:
                        function.calls.add(node.name)
                    else:
                        builtin = self.builtins.get(node.name)
                        if builtin is not None and builtin.blocking:
                            yields = True
            direct[name] = yields
        changed = True
        while changed:
            changed = False
            for name, function in self.functions.items():
                if function.may_yield:
                    continue
                if direct[name] or any(self.functions[c].may_yield for c in function.calls):
                    function.may_yield = True
                    changed = True

    def _check_secondary(self, body: Sequence[ast.Stmt]) -> None:
        """Refuse a secondary program that could consume physical time, before it starts.

        A ``sec`` program runs beside the main program and must finish within one control
        step: it may not sleep, move, wait (``sync``, ``join``) or run threads. The controller
        stops such a program with "Runtime is too much behind"; here it does not compile.
        """
        for node in _own_nodes(body):
            what = ""
            if isinstance(node, ast.Join):
                what = "join"
            elif isinstance(node, ast.Run) or (
                isinstance(node, ast.FunctionDef) and node.kind == "thread"
            ):
                what = "a thread"
            elif isinstance(node, ast.Call):
                function = self.functions.get(node.name)
                if function is not None:
                    what = node.name if function.may_yield else ""
                else:
                    builtin = self.builtins.get(node.name)
                    what = node.name if builtin is not None and builtin.blocking else ""
            if what:
                raise URScriptSyntaxError(
                    f"{SECONDARY_PROGRAM_ERROR}: {what!r} consumes physical time "
                    "(Runtime is too much behind); a secondary program must finish "
                    "within one control step",
                    node.line,
                    node.column,
                )

    def global_expr(self, expr: ast.Expr) -> Code:
        """A parameter default: evaluated in the global scope when a call leaves it out."""
        saved = (self.program_level, self.local_names)
        self.program_level, self.local_names = True, frozenset()
        try:
            code = self.expr(expr)
        finally:
            self.program_level, self.local_names = saved
        if code.gen:
            raise URScriptSyntaxError(
                "a parameter default cannot consume time", expr.line, expr.column
            )
        g = self.g
        fn = code.fn
        return lambda _loc: fn(g)

    # -- blocks and statements --------------------------------------------------------------

    def block(self, body: Sequence[ast.Stmt]) -> Compiled:
        compiled: list[tuple[Code, bool, tuple[int, int]]] = []
        for stmt in body:
            if isinstance(stmt, ast.FunctionDef):
                continue  # defined when the program is loaded
            checkpoint()  # compiling beside the control clock (off it, this does nothing)
            code = self.statement(stmt)
            compiled.append((code.fn, code.gen, (stmt.line, stmt.column)))
        state = self.state
        if not any(gen for _, gen, _ in compiled):
            items = tuple((fn, pos) for fn, _, pos in compiled)
            if len(items) == 1:
                only, only_pos = items[0]

                def run_one(loc: Loc) -> Any:
                    state.pos = only_pos
                    return only(loc)

                return Compiled(run_one, False)

            def run_block(loc: Loc) -> Any:
                for fn, pos in items:
                    state.pos = pos
                    result = fn(loc)
                    if result is not None:
                        return result
                return None

            return Compiled(run_block, False)
        gen_items = tuple(compiled)

        def run_gen_block(loc: Loc) -> Generator[Any, None, Any]:
            for fn, gen, pos in gen_items:
                state.pos = pos
                if gen:
                    result = yield from fn(loc)
                else:
                    result = fn(loc)
                if result is not None:
                    return result
            return None

        return Compiled(run_gen_block, True)

    def statement(self, stmt: ast.Stmt) -> Compiled:
        method = getattr(self, "stmt_" + type(stmt).__name__)
        code: Compiled = method(stmt)
        return code

    def stmt_ExprStmt(self, stmt: ast.ExprStmt) -> Compiled:
        code = self.expr(stmt.expr)
        fn = code.fn
        if code.gen:

            def run_gen_expr(loc: Loc) -> Generator[Any, None, Any]:
                yield from fn(loc)
                return None

            return Compiled(run_gen_expr, True)

        def run_expr(loc: Loc) -> Any:
            fn(loc)
            return None

        return Compiled(run_expr, False)

    def stmt_Assign(self, stmt: ast.Assign) -> Compiled:
        value = self.expr(stmt.value)
        return self.store(stmt.target, value)

    def stmt_Declare(self, stmt: ast.Declare) -> Compiled:
        if stmt.value is None:
            return Compiled(lambda loc: None, False)
        value = self.expr(stmt.value)
        target = ast.Name(stmt.name, line=stmt.line, column=stmt.column)
        if stmt.scope == "global" or self.program_level:
            return self.store_name(target, value, is_global=True)
        return self.store_name(target, value, is_global=False)

    def stmt_If(self, stmt: ast.If) -> Compiled:
        branches = [(self.expr(b.test), self.block(b.body), b.test) for b in stmt.branches]
        orelse = self.block(stmt.orelse) if stmt.orelse else None
        any_gen = any(t.gen or b.gen for t, b, _ in branches) or (orelse is not None and orelse.gen)
        if not any_gen:
            if len(branches) == 1:
                (test_c, body_c, test_node) = branches[0]
                test, body = test_c.fn, body_c.fn
                other = orelse.fn if orelse is not None else None

                def run_if(loc: Loc) -> Any:
                    c = test(loc)
                    if c is True or (c is not False and condition(c, test_node)):
                        return body(loc)
                    if other is not None:
                        return other(loc)
                    return None

                return Compiled(run_if, False)
            plain = tuple((t.fn, b.fn, n) for t, b, n in branches)
            other_plain = orelse.fn if orelse is not None else None

            def run_if_chain(loc: Loc) -> Any:
                for test, body, node in plain:
                    c = test(loc)
                    if c is True or (c is not False and condition(c, node)):
                        return body(loc)
                if other_plain is not None:
                    return other_plain(loc)
                return None

            return Compiled(run_if_chain, False)
        gens = tuple((generator_of(t), generator_of(b), n) for t, b, n in branches)
        other_gen = generator_of(orelse) if orelse is not None else None

        def run_gen_if(loc: Loc) -> Generator[Any, None, Any]:
            for test, body, node in gens:
                c = yield from test(loc)
                if c is True or (c is not False and condition(c, node)):
                    result = yield from body(loc)
                    return result
            if other_gen is not None:
                result = yield from other_gen(loc)
                return result
            return None

        return Compiled(run_gen_if, True)

    def stmt_While(self, stmt: ast.While) -> Compiled:
        test_c = self.expr(stmt.test)
        body_c = self.block(stmt.body)
        weight = max(1, _weight(stmt.body))
        state = self.state
        line, column = stmt.line, stmt.column
        test_node = stmt.test

        def too_long() -> URScriptRuntimeError:
            return URScriptRuntimeError("infinite loop detected", line, column)

        if not (test_c.gen or body_c.gen):
            test, body = test_c.fn, body_c.fn

            def run_while(loc: Loc) -> Any:
                while True:
                    c = test(loc)
                    if c is not True and (c is False or not condition(c, test_node)):
                        return None
                    state.left -= weight
                    if state.left < 0:
                        raise too_long()
                    result = body(loc)
                    if result is not None:
                        if result is CONTINUE:
                            continue
                        return None if result is BREAK else result

            return Compiled(run_while, False)
        test_g, body_g = generator_of(test_c), generator_of(body_c)

        def run_gen_while(loc: Loc) -> Generator[Any, None, Any]:
            while True:
                c = yield from test_g(loc)
                if c is not True and (c is False or not condition(c, test_node)):
                    return None
                state.left -= weight
                if state.left < 0:
                    raise too_long()
                result = yield from body_g(loc)
                if result is not None:
                    if result is CONTINUE:
                        continue
                    return None if result is BREAK else result

        return Compiled(run_gen_while, True)

    def stmt_Return(self, stmt: ast.Return) -> Compiled:
        if stmt.value is None:
            return Compiled(lambda loc: RETURN_NONE, False)
        code = self.expr(stmt.value)
        fn = code.fn
        if code.gen:

            def run_gen_return(loc: Loc) -> Generator[Any, None, Any]:
                value = yield from fn(loc)
                return Return(value)

            return Compiled(run_gen_return, True)
        return Compiled(lambda loc: Return(fn(loc)), False)

    def stmt_Break(self, stmt: ast.Break) -> Compiled:
        return Compiled(lambda loc: BREAK, False)

    def stmt_Continue(self, stmt: ast.Continue) -> Compiled:
        return Compiled(lambda loc: CONTINUE, False)

    def stmt_Halt(self, stmt: ast.Halt) -> Compiled:
        def run_halt(loc: Loc) -> Any:
            raise Halt()

        return Compiled(run_halt, False)

    def stmt_EnterCritical(self, stmt: ast.EnterCritical) -> Compiled:
        enter = self.interp._enter_critical
        return Compiled(lambda loc: enter(), False)

    def stmt_ExitCritical(self, stmt: ast.ExitCritical) -> Compiled:
        leave = self.interp._exit_critical
        return Compiled(lambda loc: leave(), False)

    def stmt_Label(self, stmt: ast.Label) -> Compiled:
        set_label = self.interp._set_label
        number, text = stmt.number, stmt.text
        return Compiled(lambda loc: set_label(number, text), False)

    def stmt_Kill(self, stmt: ast.Kill) -> Compiled:
        code = self.expr(stmt.handle)
        kill = self.interp._kill
        fn = code.fn
        if code.gen:

            def run_gen_kill(loc: Loc) -> Generator[Any, None, Any]:
                kill((yield from fn(loc)))
                return None

            return Compiled(run_gen_kill, True)
        return Compiled(lambda loc: kill(fn(loc)), False)

    def stmt_Join(self, stmt: ast.Join) -> Compiled:
        handle = generator_of(self.expr(stmt.handle))
        interp = self.interp
        state = self.state
        line, column = stmt.line, stmt.column

        def run_join(loc: Loc) -> Generator[Any, None, Any]:
            target = interp._thread_of((yield from handle(loc)))
            if target is None:
                return None
            if target is state.thread:
                raise URScriptRuntimeError("a thread cannot join itself", line, column)
            while not target.done:
                yield target
            return None

        return Compiled(run_join, True)

    # -- stores -----------------------------------------------------------------------------

    def store(self, target: ast.Expr, value: Compiled) -> Compiled:
        if isinstance(target, ast.Name):
            return self.store_name(target, value, self.is_global(target.id))
        if isinstance(target, ast.Index):
            return self.store_index(target, value)
        if isinstance(target, ast.Member):
            return self.store_member(target, value)
        raise URScriptSyntaxError("cannot assign to this expression", target.line, target.column)

    def store_name(self, target: ast.Name, value: Compiled, is_global: bool) -> Compiled:
        name = target.id
        fn = value.fn
        g = self.g
        if value.gen:

            def store_gen(loc: Loc) -> Generator[Any, None, Any]:
                new_value = yield from fn(loc)
                (g if is_global else loc)[name] = new_value
                return None

            return Compiled(store_gen, True)
        if is_global:

            def store_global(loc: Loc) -> Any:
                g[name] = fn(loc)
                return None

            return Compiled(store_global, False)

        def store_local(loc: Loc) -> Any:
            loc[name] = fn(loc)
            return None

        return Compiled(store_local, False)

    def store_index(self, target: ast.Index, value: Compiled) -> Compiled:
        # container[i] = v  is  container = (a copy of container with element i replaced)
        container = self.expr(target.target)
        index = self.expr(target.index)
        second = self.expr(target.second) if target.second is not None else None
        node = target
        parts = [container, index, value] + ([second] if second is not None else [])
        if any(p.gen for p in parts):
            if second is None:
                replaced_gen = apply_gen((container, index, value), set_item, node)
            else:
                replaced_gen = apply_gen((container, index, second, value), _set_item2, node)
            return self.store(target.target, replaced_gen)
        get_container, get_index, get_value = container.fn, index.fn, value.fn
        get_second = second.fn if second is not None else None

        def replaced(loc: Loc) -> Any:
            try:
                outer = get_container(loc)
                at = get_index(loc)
                if get_second is None:
                    return set_item(outer, at, get_value(loc))
                at2 = get_second(loc)
                inner = get_item(outer, at)
                return set_item(outer, at, set_item(inner, at2, get_value(loc)))
            except ValueFault as exc:
                raise fault_at(exc, node) from None

        return self.store(target.target, Compiled(replaced, False))

    def store_member(self, target: ast.Member, value: Compiled) -> Compiled:
        container = self.expr(target.target)
        name = target.name
        node = target
        if container.gen or value.gen:
            replaced_gen = apply_gen(
                (container, value), lambda outer, new: set_member(outer, name, new), node
            )
            return self.store(target.target, replaced_gen)
        get_container, get_value = container.fn, value.fn

        def replaced(loc: Loc) -> Any:
            try:
                return set_member(get_container(loc), name, get_value(loc))
            except ValueFault as exc:
                raise fault_at(exc, node) from None

        return self.store(target.target, Compiled(replaced, False))


def _set_item2(outer: Any, at: Any, at2: Any, value: Any) -> Any:
    """``outer[at][at2] = value`` as values: a copy of ``outer`` with one element replaced."""
    return set_item(outer, at, set_item(get_item(outer, at), at2, value))
