"""The URScript interpreter as the simulator's program runner.

:class:`URScriptRunner` is the :class:`~urwire.sim.program_runner.ProgramRunner` the simulator
gives its :class:`~urwire.sim.script_commands.ScriptReceiver` for every program sent to the
script ports or started from the dashboard: it parses and compiles the program (off the control
step), then steps it, and reports what happens in the controller's own words
(RUNTIME_EXCEPTION texts such as ``syntax_error_on_line:3:...``, TEXT and POPUP robot messages
for ``textmsg`` and ``popup``).
"""

from __future__ import annotations

import functools

from urwire.enums import MessageSource
from urwire.primary.messages import PopupMessage, ProgramLabelMessage, TextMessage
from urwire.sim.program_runner import RunnerEnvironment, ScriptCompileError, ScriptRuntimeError
from urwire.sim.urscript import ast
from urwire.sim.urscript.builtins import BUILTINS
from urwire.sim.urscript.context import ScriptContext, ScriptMessage, discard_message
from urwire.sim.urscript.errors import URScriptRuntimeError, URScriptSyntaxError
from urwire.sim.urscript.interpreter import Interpreter
from urwire.sim.urscript.parser import parse


@functools.lru_cache(maxsize=8)
def _parse_cached(program_text: str) -> ast.Program:
    """Parse once per text: drivers send the same program each time they (re)connect, and the
    syntax tree is immutable, so a repeat costs only its compile."""
    return parse(program_text)


class URScriptRunner:
    """Runs one program on the interpreter, one control step per :meth:`step`."""

    def __init__(self, environment: RunnerEnvironment) -> None:
        self.environment = environment
        self.context = ScriptContext(environment.robot, message=self._message)
        self.interpreter = Interpreter(BUILTINS, self.context, on_label=self._label)
        self.interpreter.release = environment.release
        self._text = ""
        self._steps = 0

    def compile(self, program_text: str, name: str) -> None:
        """Lex, parse and compile; touches nothing but this runner (no robot lock needed)."""
        self._text = program_text
        try:
            self.interpreter.load(_parse_cached(program_text))
        except URScriptSyntaxError as exc:
            raise ScriptCompileError(exc.line, exc.column, self._compile_text(exc)) from None

    def start(self) -> None:
        self._steps = 0
        self.interpreter.start()

    def step(self) -> bool:
        self._steps += 1
        alive = self.interpreter.step()
        if not alive and self._steps == 1 and self.interpreter.error is None:
            return True  # a program shows as PLAYING for at least one control step
        robot = self.environment.robot
        robot.script_control_line = self.interpreter.current_line if alive else 0
        if not alive:
            self.context.close()
            error = self.interpreter.error
            self.interpreter.unload()
            self._release()
            if error is not None:
                raise ScriptRuntimeError(error.line, error.column, self._runtime_text(error))
        return alive

    def stop(self) -> None:
        self.interpreter.unload()
        self.context.close()
        self.environment.robot.script_control_line = 0
        self._release()

    def _release(self) -> None:
        """Cut the references back to this runner (its callbacks), so reference counting frees
        a finished program: the simulator freezes compiled programs out of the cyclic
        collector's way (``urwire.sim.pauses``), which then never sees them again."""
        self.context.message = discard_message
        self.interpreter.on_label = None

    # -- reporting -------------------------------------------------------------------------

    def _source_line(self, line: int) -> str:
        lines = self._text.splitlines()
        return lines[line - 1].strip() if 0 < line <= len(lines) else ""

    def _compile_text(self, error: URScriptSyntaxError) -> str:
        message = error.message
        if message.startswith("compile_error"):
            return message
        return f"syntax_error_on_line:{error.line}:{self._source_line(error.line)}: {message}"

    def _runtime_text(self, error: URScriptRuntimeError) -> str:
        return error.message

    def _label(self, number: int | float, text: str) -> None:
        env = self.environment
        env.robot.program_label = (int(number), text)
        # The controller reports each PolyScope label passed (what a pendant highlights).
        env.emit(
            ProgramLabelMessage(
                int(number), text, timestamp=env.timestamp, source=MessageSource.RT_MACHINE
            )
        )

    def _message(self, message: ScriptMessage) -> None:
        env = self.environment
        kind = message.kind
        if kind == "text":
            env.emit(
                TextMessage(message.text, timestamp=env.timestamp, source=MessageSource.RT_MACHINE)
            )
            return
        env.emit(
            PopupMessage(
                warning=kind == "warning",
                error=kind == "error",
                blocking=message.blocking,
                title=(message.title or "").encode("utf-8")[:255].decode("utf-8", "ignore"),
                text=message.text,
                timestamp=env.timestamp,
                source=MessageSource.RT_MACHINE,
            )
        )
