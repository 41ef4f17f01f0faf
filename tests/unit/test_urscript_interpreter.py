"""The URScript interpreter: semantics, threads and scheduling by control steps, errors."""

from __future__ import annotations

import math
import re
from collections.abc import Generator
from pathlib import Path
from typing import Any

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from urwire.sim.urscript import (
    Builtin,
    Interpreter,
    Param,
    Pose,
    ThreadHandle,
    URScriptRuntimeError,
    URScriptSyntaxError,
    parse,
)
from urwire.sim.urscript.values import ValueFault

CORPUS = sorted((Path(__file__).parent / "urscript_corpus").glob("*.script"))
PERIOD = 0.002


def fmt(value: Any, nested: bool = False) -> str:
    if isinstance(value, bool):
        return "True" if value else "False"
    if isinstance(value, float):
        return repr(value)
    if isinstance(value, Pose):
        return "p[" + ", ".join(fmt(v, True) for v in value) + "]"
    if isinstance(value, list):
        return "[" + ", ".join(fmt(v, True) for v in value) + "]"
    if isinstance(value, str) and nested:
        return repr(value)
    return str(value)


class Harness:
    """An interpreter with a small builtin table; ``ctx`` of every builtin is this object."""

    def __init__(self, text: str, **options: Any) -> None:
        self.out: list[str] = []
        self.records: list[Any] = []
        self.events: list[tuple[Any, ...]] = []
        self.steps = 0
        self.cleanups = 0
        builtins = {
            "textmsg": Builtin("textmsg", self._textmsg, (Param("s1"), Param("s2", ""))),
            "sleep": Builtin("sleep", self._sleep, (Param("t"),), blocking=True),
            "sync": Builtin("sync", self._sync, (), blocking=True),
            "wait_steps": Builtin("wait_steps", self._wait_steps, (Param("n"),), blocking=True),
            "instant": Builtin("instant", self._instant, (Param("v", 7),), blocking=True),
            "now": Builtin("now", lambda ctx: ctx.steps),
            "record": Builtin("record", self._record, (Param("value"),)),
            "fail": Builtin("fail", self._fail, (Param("text"),)),
            "movej": Builtin(
                "movej",
                self._movej,
                (Param("q"), Param("a", 1.4), Param("v", 1.05), Param("t", 0), Param("r", 0)),
                blocking=True,
            ),
        }
        self.interp = Interpreter(
            builtins,
            self,
            on_start=lambda name: self.events.append(("start", name)),
            on_stop=lambda name, error: self.events.append(("stop", name, error)),
            on_error=lambda error: self.events.append(("error", error)),
            on_label=lambda number, text: self.events.append(("label", number, text)),
            **options,
        )
        self.interp.load(parse(text))
        self.interp.start()

    # builtins
    def _textmsg(self, ctx: Harness, s1: Any, s2: Any) -> None:
        assert ctx is self
        self.out.append(fmt(s1) + fmt(s2))

    def _sleep(self, ctx: Harness, t: float) -> Generator[None, None, None]:
        for _ in range(max(1, round(t / PERIOD))):
            yield

    def _sync(self, ctx: Harness) -> Generator[None, None, None]:
        yield

    def _wait_steps(self, ctx: Harness, n: int) -> Generator[None, None, int]:
        try:
            for _ in range(n):
                yield
        finally:
            self.cleanups += 1
        return n * 10

    def _instant(self, ctx: Harness, v: int) -> int:
        return v  # a blocking builtin may answer at once

    def _record(self, ctx: Harness, value: Any) -> None:
        self.records.append(value)

    def _fail(self, ctx: Harness, text: str) -> None:
        raise ValueError(text)

    def _movej(
        self, ctx: Harness, q: Any, a: float, v: float, t: float, r: float
    ) -> Generator[None, None, None]:
        self.records.append((q, a, v, t, r))
        yield

    # driving
    def step(self) -> bool:
        self.steps += 1
        return self.interp.step()

    def run(self, max_steps: int = 10_000) -> int:
        """Step until the program ends; the number of steps it took."""
        while self.interp.running:
            assert self.steps < max_steps, "the program did not end"
            self.step()
        return self.steps

    @property
    def error(self) -> URScriptRuntimeError | None:
        return self.interp.error

    @property
    def variables(self) -> Any:
        return self.interp.variables


def run(text: str, **options: Any) -> Harness:
    harness = Harness(text, **options)
    harness.run()
    return harness


def prog(body: str) -> str:
    """``body`` (lines without indentation) wrapped in ``def main():``."""
    lines = "".join("  " + line + "\n" for line in body.strip("\n").splitlines())
    return "def main():\n" + lines + "end\n"


def value_of(expression: str) -> Any:
    harness = run(prog(f"result = {expression}"))
    assert harness.error is None, harness.error
    return harness.variables["result"]


def runtime_error(text: str) -> URScriptRuntimeError:
    harness = run(text)
    assert harness.error is not None, "expected a runtime error"
    return harness.error


# --- the corpus ------------------------------------------------------------------------------


def expectations(text: str) -> list[str]:
    return [m.group(1).rstrip() for m in re.finditer(r"# expect: (.*)", text)]


@pytest.mark.parametrize("path", CORPUS, ids=lambda p: p.stem)
def test_corpus_programs_print_what_they_expect(path: Path) -> None:
    text = path.read_text()
    harness = run(text)
    assert harness.error is None, harness.error
    assert harness.out == expectations(text)
    assert harness.events[0] == ("start", parse(text).name)
    assert harness.events[-1] == ("stop", parse(text).name, None)


# --- values and operators --------------------------------------------------------------------


@pytest.mark.parametrize(
    ("expression", "expected"),
    [
        ("7 / 2", 3.5),
        ("6 / 3", 2.0),
        ("7 % 3", 1),
        ("-7 % 3", -1),
        ("7 % -3", 1),
        ("-7.5 % 2", -1.5),
        ("2 * 3 + 1", 7),
        ("2 * (3 + 1)", 8),
        ("10 - 2 - 3", 5),
        ("2.0 * 3", 6.0),
        ("1 < 2 and 2 < 3", True),
        ("not True or True", True),
        ("True xor False xor True", False),
        ("1 == True", False),
        ("[1, 2] != [1, 3]", True),
        ("[1, 2] == [1, 2, 3]", False),
        ("p[1, 2, 3, 0, 0, 0] == [1, 2, 3, 0, 0, 0]", True),
        ('"a" + "b"', "ab"),
        ("[[1, 2], [3, 4]] * 2", [[2, 4], [6, 8]]),
        ("None == None", True),
        ("1.0 * 0", 0.0),
    ],
)
def test_operators(expression: str, expected: Any) -> None:
    result = value_of(expression)
    assert result == expected
    assert type(result) is type(expected)


def test_integer_and_float_types_are_kept() -> None:
    assert type(value_of("3 + 4")) is int
    assert type(value_of("3 + 4.0")) is float
    assert type(value_of("8 / 4")) is float


def test_pose_arithmetic_gives_poses() -> None:
    result = value_of("p[1, 0, 0, 0, 0, 0] + [0, 1, 0, 0, 0, 0]")
    assert isinstance(result, Pose)
    assert tuple(result) == (1.0, 1.0, 0.0, 0.0, 0.0, 0.0)
    assert isinstance(value_of("p[1, 0, 0, 0, 0, 0] * 2"), Pose)


def test_pose_value() -> None:
    pose = Pose([1, 2, 3, 4, 5, 6])
    assert (pose.x, pose.y, pose.z, pose.rx, pose.ry, pose.rz) == (1, 2, 3, 4, 5, 6)
    assert pose[5] == 6.0 and all(type(v) is float for v in pose)
    assert repr(pose) == "p[1.0, 2.0, 3.0, 4.0, 5.0, 6.0]"
    assert pose.replace(0, 9)[0] == 9.0 and pose[0] == 1.0
    with pytest.raises(ValueFault):
        Pose([1, 2, 3])
    with pytest.raises(ValueFault):
        Pose([1, 2, 3, 4, 5, "x"])  # type: ignore[list-item]


@settings(max_examples=60, deadline=None)
@given(
    st.lists(st.integers(-50, 50), min_size=2, max_size=6),
    st.lists(st.sampled_from(["+", "-", "*"]), min_size=5, max_size=5),
)
def test_integer_expressions_match_python(numbers: list[int], ops: list[str]) -> None:
    text = str(numbers[0])
    for op, number in zip(ops, numbers[1:], strict=False):
        text += f" {op} ({number})"
    assert value_of(text) == eval(text)  # the same semantics for + - * on integers


@settings(max_examples=60, deadline=None)
@given(st.integers(-1000, 1000), st.integers(-1000, 1000).filter(lambda b: b != 0))
def test_division_and_modulo(a: int, b: int) -> None:
    harness = run(prog(f"q = {a} / ({b})\nr = {a} % ({b})"))
    assert harness.variables["q"] == a / b
    assert harness.variables["r"] == int(math.fmod(a, b))


# --- variables and scopes --------------------------------------------------------------------


def test_list_values_are_copied_not_shared() -> None:
    harness = run(prog("a = [1, [2, 3]]\nb = a\nb[1][0] = 9\nc = b[1]\nc[1] = 7"))
    assert harness.variables["a"] == [1, [2, 3]]
    assert harness.variables["b"] == [1, [9, 3]]
    assert harness.variables["c"] == [9, 7]


def test_global_declared_in_one_function_is_seen_by_another() -> None:
    text = prog(
        """
def setter():
  global shared = 5
end
def getter():
  return shared
end
setter()
x = getter()
"""
    )
    assert run(text).variables["x"] == 5


def test_function_locals_do_not_leak() -> None:
    text = prog("def f():\n  inner = 3\n  return inner\nend\nx = f()")
    harness = run(text)
    assert harness.variables["x"] == 3
    assert "inner" not in harness.variables


def test_threads_have_their_own_locals() -> None:
    text = prog(
        """
thread t():
  mine = 1
  while mine < 3:
    mine = mine + 1
    sync()
  end
  record(mine)
end
h = run t()
join h
"""
    )
    harness = run(text)
    assert harness.records == [3]
    assert "mine" not in harness.variables


def test_constants_are_globals() -> None:
    harness = run(prog("x = pi * 2"), constants={"pi": math.pi})
    assert harness.variables["x"] == pytest.approx(2 * math.pi)


def test_restart_resets_the_globals() -> None:
    harness = run(prog("x = 1\nrecord(x)\nx = x + 1"))
    harness.interp.start()
    harness.run()
    assert harness.records == [1, 1]


# --- calls -----------------------------------------------------------------------------------


def test_builtin_keyword_arguments_and_defaults() -> None:
    harness = run(prog("movej([1, 2], v=0.5)\nmovej([3], 2.0, r=0.1, t=3)"))
    assert harness.records == [([1, 2], 1.4, 0.5, 0, 0), ([3], 2.0, 1.05, 3, 0.1)]


def test_blocking_builtin_value_and_duration() -> None:
    harness = run(prog("start = now()\nx = wait_steps(3)\nrecord(now() - start)\ny = instant()"))
    assert harness.variables["x"] == 30
    assert harness.records == [3]
    assert harness.variables["y"] == 7


def test_blocking_call_inside_an_expression() -> None:
    harness = run(prog("x = [1, wait_steps(2) + 1]\ny = p[0, 0, 0, 0, 0, instant(5)]"))
    assert harness.variables["x"] == [1, 21]
    assert harness.variables["y"][5] == 5.0


def test_matrix_element_whose_operands_consume_time() -> None:
    harness = run(
        prog(
            "m = [[1, 2], [3, 4]]\n"
            "a = m[instant(1), 0]\nb = m[1, instant(1)]\nc = m[0, 1]\nd = [m, 5][instant(0), 1]"
        )
    )
    assert [harness.variables[name] for name in "abcd"] == [3, 4, 2, [3, 4]]


def test_user_function_that_waits() -> None:
    text = prog(
        """
def slow(n):
  wait_steps(n)
  return n + 1
end
a = now()
b = slow(4)
record(now() - a)
"""
    )
    harness = run(text)
    assert harness.variables["b"] == 5
    assert harness.records == [4]


@pytest.mark.parametrize(
    ("call", "column", "fragment"),
    [
        ("movej()", 3, "missing the argument 'q'"),
        ("movej([1], 1, 2, 3, 4, 5)", 3, "takes 5 arguments, not 6"),
        ("movej([1], speed=1)", 14, "has no parameter 'speed'"),
        ("movej([1], 1, a=2)", 17, "got 'a' twice"),
        ("nosuch(1)", 3, "unknown function 'nosuch'"),
        ("h = run f()", 7, "'f' is a function, not a thread"),
        ("h = run nothing()", 7, "'nothing' is not a thread"),
        ("t()", 3, "is a thread: start it with 'run t()'"),
        ("x = p[1, 2, 3]", 7, "a pose has 6 values"),
        ("f(1)", 3, "takes 0 arguments, not 1"),
    ],
)
def test_load_errors(call: str, column: int, fragment: str) -> None:
    text = "def main():\n  def f():\n  end\n  thread t():\n  end\n  " + call + "\nend\n"
    with pytest.raises(URScriptSyntaxError) as info:
        Harness(text)
    assert fragment in info.value.message
    assert (info.value.line, info.value.column) == (6, column)


def test_unknown_function_fails_at_run_time_when_not_strict() -> None:
    harness = run(prog("record(1)\nnosuch()\nrecord(2)"), strict=False)
    assert harness.records == [1]
    assert harness.error is not None and "nosuch" in harness.error.message
    assert (harness.error.line, harness.error.column) == (3, 3)


def test_user_functions_shadow_builtins() -> None:
    harness = run(prog('def record(x):\n  textmsg("mine ", x)\nend\nrecord(1)'))
    assert harness.out == ["mine 1"]
    assert harness.records == []


def test_deep_recursion_is_a_runtime_error() -> None:
    error = runtime_error(prog("def down(n):\n  return down(n + 1)\nend\ndown(0)"))
    assert "nested more than" in error.message
    assert error.line == 3


def test_recursion_within_the_limit() -> None:
    text = prog(
        "def count(n):\n  if n == 0:\n    return 0\n  end\n  return 1 + count(n - 1)\nend\n"
        "x = count(90)"
    )
    assert run(text).variables["x"] == 90


# --- runtime errors --------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("body", "line", "column", "fragment"),
    [
        ('x = 1\ny = x + "a"', 3, 7, "cannot combine int and string"),
        ("y = undefined + 1", 2, 7, "variable 'undefined' is not initialized"),
        ("def f():\n  return later\nend\nx = f()\nglobal later = 1", 3, 12, "'later' is not"),
        ("m = [[1, 2]]\nx = m[0, 2]", 3, 7, "index 2 is out of range"),
        ("m = [[1, 2]]\nx = m[instant(0), 2]", 3, 7, "index 2 is out of range"),
        ("m = [1]\nx = m[0, 0]", 3, 7, "cannot be indexed"),
        ('x = "a" < "b"', 2, 7, "cannot compare"),
        ("l = [1, 2]\nx = l[2]", 3, 7, "index 2 is out of range"),
        ("l = [1, 2]\nl[-1] = 0", 3, 3, "index -1 is out of range"),
        ("x = 1 / 0", 2, 7, "division by zero"),
        ("x = 5 % 0", 2, 7, "modulo by zero"),
        ('if "yes":\nend', 2, 6, "must be a boolean"),
        ("x = [1, 2] + [1]", 2, 7, "same length"),
        ("x = 3\ny = x[0]", 3, 7, "cannot be indexed"),
        ("x = p[0, 0, 0, 0, 0, 0]\ny = x.w", 3, 7, "no member 'w'"),
        ("x = p[0, 0, 0, 0, 0, [1]]", 2, 7, "numbers"),
        ('fail("broken")', 2, 3, "fail: broken"),
        ("x = 1 < [1]", 2, 7, "cannot compare"),
        ('x = -"s"', 2, 7, "cannot be applied"),
        ("x = not [1]", 2, 11, "must be a boolean"),
    ],
)
def test_runtime_errors_have_positions(body: str, line: int, column: int, fragment: str) -> None:
    harness = run(prog(body))
    error = harness.error
    assert error is not None
    assert fragment in error.message
    assert (error.line, error.column) == (line, column), error
    assert ("error", error) in harness.events
    assert harness.events[-1] == ("stop", "main", error)
    assert not harness.interp.running


def test_runtime_error_in_a_thread_stops_the_program() -> None:
    text = prog(
        """
thread bad():
  sync()
  x = 1 / 0
end
run bad()
while True:
  sync()
end
"""
    )
    harness = run(text)
    assert harness.error is not None and (harness.error.line, harness.error.column) == (4, 9)
    assert harness.steps == 2


def test_builtin_raising_a_positioned_error_keeps_it() -> None:
    def raiser(ctx: Any) -> None:
        raise URScriptRuntimeError("custom failure")

    interp = Interpreter({"boom": Builtin("boom", raiser)}, None)
    interp.load(parse("def m():\n  x = 1\n  boom()\nend\n"))
    interp.start()
    assert not interp.step()
    assert interp.error is not None
    assert (interp.error.message, interp.error.line, interp.error.column) == (
        "custom failure",
        3,
        3,
    )


def test_errors_derive_from_script_error() -> None:
    from urwire.errors import Error, ScriptError

    assert issubclass(URScriptRuntimeError, ScriptError)
    assert issubclass(URScriptSyntaxError, ScriptError)
    assert issubclass(URScriptSyntaxError, Error)
    error = URScriptRuntimeError("x", 3, 4)
    assert str(error) == "line 3, column 4: x"
    assert str(URScriptRuntimeError("no position")) == "no position"


# --- the budget: infinite loops --------------------------------------------------------------


def test_infinite_loop_is_detected_within_one_step() -> None:
    harness = Harness(prog("x = 0\nwhile True:\n  x = x + 1\nend"))
    assert not harness.step()
    error = harness.error
    assert error is not None
    assert error.message == "infinite loop detected"
    assert (error.line, error.column) == (3, 3)


def test_infinite_loop_in_a_thread() -> None:
    text = prog("thread spin():\n  while True:\n  end\nend\nrun spin()\nwhile True:\n  sync()\nend")
    harness = run(text)
    assert harness.error is not None and harness.error.message == "infinite loop detected"
    assert harness.error.line == 3


def test_long_computation_within_the_budget_runs() -> None:
    text = prog("i = 0\ns = 0\nwhile i < 20000:\n  s = s + i\n  i = i + 1\nend")
    harness = Harness(text)
    assert not harness.step()
    assert harness.error is None
    assert harness.variables["s"] == sum(range(20000))


def test_a_loop_that_consumes_time_is_not_an_infinite_loop() -> None:
    harness = Harness(prog("n = 0\nwhile True:\n  n = n + 1\n  sync()\nend"))
    for _ in range(300):
        assert harness.step()
    assert harness.variables["n"] == 300
    assert harness.error is None


def test_budget_is_configurable() -> None:
    text = prog("i = 0\nwhile i < 100:\n  i = i + 1\nend")
    assert run(text, max_ops_per_step=50).error is not None
    assert run(text, max_ops_per_step=500).error is None


# --- threads and steps -----------------------------------------------------------------------


def test_threads_interleave_by_steps() -> None:
    text = prog(
        """
thread a():
  i = 0
  while i < 3:
    record(["a", i, now()])
    sync()
    i = i + 1
  end
end
thread b():
  i = 0
  while i < 2:
    record(["b", i, now()])
    sleep(0.004)
    i = i + 1
  end
end
ha = run a()
hb = run b()
join ha
join hb
record(["main", now()])
"""
    )
    harness = run(text)
    assert harness.records == [
        ["a", 0, 1],
        ["b", 0, 1],
        ["a", 1, 2],
        ["a", 2, 3],
        ["b", 1, 3],
        ["main", 5],
    ]


def test_sleep_takes_its_time() -> None:
    harness = run(prog("a = now()\nsleep(0.1)\nrecord(now() - a)"))
    assert harness.records == [50]


def test_program_stays_running_for_the_first_step() -> None:
    harness = Harness(prog("record(1)"))
    assert harness.interp.running
    assert harness.records == []
    assert not harness.step()
    assert harness.records == [1]
    assert not harness.step()  # stays stopped


def test_join_continues_in_the_step_the_thread_ends() -> None:
    text = prog(
        """
thread quick():
  wait_steps(2)
  record(["quick done", now()])
end
h = run quick()
join h
record(["joined", now()])
"""
    )
    harness = run(text)
    assert harness.records == [["quick done", 3], ["joined", 3]]


def test_a_thread_started_later_runs_in_the_same_step() -> None:
    text = prog("thread t():\n  record(now())\nend\nsync()\nrun t()\nsync()")
    assert run(text).records == [2]


def test_run_returns_a_handle() -> None:
    harness = run(prog("thread t():\nend\nh = run t()"))
    handle = harness.variables["h"]
    assert isinstance(handle, ThreadHandle) and handle.name == "t"


def test_kill_stops_a_thread_and_cleans_up_its_wait() -> None:
    text = prog(
        """
thread waiter():
  wait_steps(100)
  record("never")
end
h = run waiter()
sleep(0.01)
kill h
sleep(0.01)
"""
    )
    harness = run(text)
    assert harness.records == []
    assert harness.cleanups == 1
    assert harness.interp.thread_count == 0


def test_a_thread_can_kill_itself() -> None:
    text = prog(
        """
thread t():
  record(1)
  kill me
  record(2)
end
me = run t()
join me
record(3)
"""
    )
    assert run(text).records == [1, 3]


def test_joining_itself_is_an_error() -> None:
    text = prog("thread t():\n  join me\nend\nme = run t()\njoin me")
    error = runtime_error(text)
    assert "cannot join itself" in error.message and error.line == 3


def test_the_program_ends_when_the_main_thread_ends() -> None:
    text = prog("thread forever():\n  wait_steps(1000)\nend\nrun forever()\nsleep(0.01)")
    harness = run(text)
    assert harness.steps == 6
    assert harness.cleanups == 1  # the thread's wait was closed
    assert harness.interp.thread_count == 0


def test_halt_in_a_thread_ends_the_program() -> None:
    text = prog("thread t():\n  sync()\n  halt\nend\nrun t()\nwhile True:\n  sync()\nend")
    harness = run(text)
    assert harness.error is None
    assert harness.steps == 2
    assert harness.events[-1] == ("stop", "main", None)


def test_halt_ends_the_program_at_once() -> None:
    harness = run(prog("record(1)\nhalt\nrecord(2)"))
    assert harness.records == [1]
    assert harness.error is None


def test_return_ends_the_program() -> None:
    assert run(prog("record(1)\nreturn\nrecord(2)")).records == [1]


def test_critical_section_is_not_interleaved() -> None:
    text = prog(
        """
thread w1():
  enter_critical
  record("w1 a")
  record("w1 b")
  exit_critical
end
thread w2():
  enter_critical
  record("w2 a")
  record("w2 b")
  exit_critical
end
a = run w1()
b = run w2()
join a
join b
"""
    )
    harness = run(text)
    assert harness.records == ["w1 a", "w1 b", "w2 a", "w2 b"]


def test_time_consuming_command_in_a_critical_section_lets_others_run() -> None:
    text = prog(
        """
thread holder():
  enter_critical
  record("in")
  sync()
  record("still in")
  exit_critical
end
thread other():
  record("other")
end
a = run holder()
b = run other()
join a
join b
"""
    )
    assert run(text).records == ["in", "other", "still in"]


def test_exit_critical_without_enter_is_harmless() -> None:
    assert run(prog("exit_critical\nrecord(1)")).records == [1]


# --- lifecycle, labels, position -------------------------------------------------------------


def test_stop_aborts_and_reports() -> None:
    harness = Harness(prog("wait_steps(100)"))
    harness.step()
    harness.interp.stop()
    assert not harness.interp.running
    assert harness.cleanups == 1
    assert harness.events == [("start", "main"), ("stop", "main", None)]
    harness.interp.stop()  # a second stop reports nothing
    assert len(harness.events) == 2
    assert not harness.step()


def test_pause_and_resume() -> None:
    harness = Harness(prog("n = 0\nwhile n < 5:\n  n = n + 1\n  sync()\nend"))
    harness.step()
    harness.interp.pause()
    assert harness.interp.paused
    for _ in range(10):
        assert harness.step()
    assert harness.variables["n"] == 1
    harness.interp.resume()
    harness.run()
    assert harness.variables["n"] == 5


def test_current_line_follows_the_main_thread() -> None:
    harness = Harness("def m():\n  x = 1\n  sleep(0.004)\n  y = 2\n  sleep(0.004)\nend\n")
    assert harness.interp.current_line == 0  # nothing executed yet
    harness.step()
    assert harness.interp.current_line == 3
    assert harness.interp.current_position == (3, 3)
    harness.step()
    harness.step()
    assert harness.interp.current_line == 5
    harness.run()
    assert harness.interp.current_line == 0


def test_labels_are_reported() -> None:
    text = 'def m():\n  $ 1 "Robot Program"\n  sync()\n  $ 2 "Waypoint_1" "breakAfter"\nend\n'
    harness = run(text)
    labels = [e for e in harness.events if e[0] == "label"]
    assert labels == [("label", 1, "Robot Program"), ("label", 2, "Waypoint_1")]
    assert harness.interp.label == (2, "Waypoint_1")


def test_bare_statement_program_has_no_name() -> None:
    harness = run("record(1)\n")
    assert harness.events[0] == ("start", None)
    assert harness.records == [1]


def test_callback_errors_do_not_break_the_step() -> None:
    def broken(name: str | None, error: Any) -> None:
        raise RuntimeError("callback bug")

    interp = Interpreter({}, None, on_stop=broken)
    interp.load(parse("x = 1\n"))
    interp.start()
    assert not interp.step()
    assert interp.variables["x"] == 1


def test_start_without_a_program() -> None:
    with pytest.raises(URScriptRuntimeError):
        Interpreter({}, None).start()


# --- secondary programs ----------------------------------------------------------------------


def test_secondary_program_runs_within_one_step() -> None:
    harness = Harness('sec side():\n  textmsg("a")\n  textmsg("b")\nend\n')
    assert harness.interp.secondary
    assert not harness.step()
    assert harness.out == ["a", "b"]
    assert harness.error is None


@pytest.mark.parametrize(
    ("body", "line", "column", "what"),
    [
        ('  textmsg("a")\n  sleep(0.1)\n', 3, 3, "'sleep'"),
        ("  if True:\n    x = 1\n    sync()\n  end\n", 4, 5, "'sync'"),
        ("  def wait_a_bit():\n    sleep(0.01)\n  end\n  wait_a_bit()\n", 5, 3, "'wait_a_bit'"),
        ("  thread t():\n    x = 1\n  end\n", 2, 3, "a thread"),
    ],
)
def test_secondary_program_that_consumes_time_does_not_compile(
    body: str, line: int, column: int, what: str
) -> None:
    with pytest.raises(URScriptSyntaxError) as info:
        Harness("sec side():\n" + body + "end\n")
    error = info.value
    assert (error.line, error.column) == (line, column)
    assert error.message.startswith("compile_error_secondary_program")
    assert what in error.message
    assert "Runtime is too much behind" in error.message


def test_secondary_program_may_call_functions_that_do_not_wait() -> None:
    text = "sec side():\n  def twice(x):\n    return 2 * x\n  end\n  textmsg(twice(2))\nend\n"
    harness = run(text)
    assert harness.error is None
    assert harness.out == ["4"]


def test_current_line_returns_to_the_caller_after_a_call() -> None:
    text = "def m():\n  def f():\n    x = 1\n    return 2\n  end\n  sleep(0.002 * f())\nend\n"
    harness = Harness(text)
    harness.step()
    assert harness.interp.current_line == 6


def test_heavy_recursion_without_waiting_is_stopped() -> None:
    text = prog(
        "def fib(n):\n  if n < 2:\n    return n\n  end\n"
        "  return fib(n - 1) + fib(n - 2)\nend\nx = fib(40)"
    )
    error = runtime_error(text)
    assert error.message == "infinite loop detected"


def test_a_builtin_may_stop_the_program() -> None:
    holder: list[Interpreter] = []

    def stop_now(ctx: Any) -> None:
        holder[0].stop()

    calls: list[Any] = []
    interp = Interpreter(
        {
            "stop_now": Builtin("stop_now", stop_now),
            "record": Builtin("record", lambda ctx, v: calls.append(v), (Param("v"),)),
        },
        None,
    )
    holder.append(interp)
    interp.load(parse("record(1)\nstop_now()\nrecord(2)\n"))
    interp.start()
    assert not interp.step()
    assert calls == [1]
    assert not interp.running


def test_a_failed_load_keeps_the_loaded_program() -> None:
    harness = Harness(prog("record(1)"))
    with pytest.raises(URScriptSyntaxError):
        harness.interp.load(parse(prog("nosuch()")))
    harness.interp.start()
    harness.run()
    assert harness.records == [1]


def test_builtins_are_duck_typed() -> None:
    from types import SimpleNamespace

    seen: list[Any] = []
    param = SimpleNamespace(name="x", default=5, required=False)
    builtin = SimpleNamespace(
        name="note", func=lambda ctx, x: seen.append((ctx, x)), params=(param,), blocking=False
    )
    interp = Interpreter({"note": builtin}, "ctx")
    interp.load(parse("note()\nnote(x=2)\n"))
    interp.start()
    interp.step()
    assert seen == [("ctx", 5), ("ctx", 2)]
