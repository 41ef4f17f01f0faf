"""Generate ``src/urwire/dashboard/_methods.py``: both dashboard clients' command methods.

Usage: ``python tools/gen_dashboard.py [-o OUTPUT]``. Every entry of the command table
(``src/urwire/dashboard/commands.json``, read by ``urwire.dashboard.commands``) becomes one
method of the blocking client and one ``async`` method of the asyncio client, with the same
name, signature and docstring, taken from the entry (``name``, ``argument``, ``argument_type``,
``returns``, ``doc``, whether it waits or has a long reply timeout): one declaration per
command, which :mod:`urwire.twin` makes a method of each client. The output is already in the
project's formatter style.
"""

from __future__ import annotations

import argparse
import re
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "src"))

from urwire.dashboard.commands import COMMANDS, CONSTANTS, DashboardCommand  # noqa: E402

DEFAULT_OUTPUT = REPO / "src" / "urwire" / "dashboard" / "_methods.py"
LINE_LENGTH = 100
INDENT = "    "

# Where the names used in the annotations come from.
TYPE_MODULES = {
    "ControllerVersion": "urwire.version",
    "OperationalMode": "urwire.enums",
    "RobotMode": "urwire.enums",
    "SafetyMode": "urwire.enums",
    "SafetyStatus": "urwire.enums",
    "PolyscopeVersion": "urwire.dashboard.commands",
    "ProgramStateReply": "urwire.dashboard.commands",
    "UserRole": "urwire.dashboard.commands",
}
BUILTIN_NAMES = {"None", "str", "bool", "float", "int"}


class GeneratorError(Exception):
    """The table has an entry the generator cannot turn into a method."""


def parameters(command: DashboardCommand[Any]) -> list[str]:
    params = ["self"]
    if command.argument is not None:
        params.append(f"{command.argument}: {command.argument_type}")
    keywords = []
    if command.wait_for is not None:
        keywords.append("wait: bool = False")
    if command.takes_timeout:
        keywords.append("timeout: float | None = None")
    if keywords:
        params += ["*", *keywords]
    return params


def call_arguments(command: DashboardCommand[Any]) -> str:
    args = [f"cmd.{constant_name(command)}"]
    if command.argument is not None:
        args.append(command.argument)
    if command.wait_for is not None:
        args.append("wait=wait")
    if command.takes_timeout:
        args.append("timeout=timeout")
    return ", ".join(args)


def constant_name(command: DashboardCommand[Any]) -> str:
    for name, entry in CONSTANTS.items():
        if entry is command:
            return name
    raise GeneratorError(f"{command!r} is not an entry of the table")


def signature(name: str, params: list[str], returns: str, prefix: str) -> list[str]:
    """``def`` line(s) as the formatter writes them: one line, else parameters on their own."""
    one_line = f"{INDENT}{prefix}def {name}({', '.join(params)}) -> {returns}:"
    if len(one_line) <= LINE_LENGTH:
        return [one_line]
    inner = f"{INDENT * 2}{', '.join(params)}"
    if len(inner) <= LINE_LENGTH:
        return [f"{INDENT}{prefix}def {name}(", inner, f"{INDENT}) -> {returns}:"]
    return [
        f"{INDENT}{prefix}def {name}(",
        *(f"{INDENT * 2}{param}," for param in params),
        f"{INDENT}) -> {returns}:",
    ]


def docstring(text: str) -> str:
    if not text:
        raise GeneratorError("every command needs a docstring (doc=...)")
    if '"""' in text or "\\" in text or "\n" in text:
        raise GeneratorError(f"docstring {text!r} must be one line without quotes or backslashes")
    return f'{INDENT * 2}"""{text}"""'


def method(command: DashboardCommand[Any]) -> list[str]:
    body = [f"{INDENT * 2}return self._session.call({call_arguments(command)})"]
    if len(body[0]) > LINE_LENGTH:
        raise GeneratorError(f"the call of {command.name} does not fit on one line")
    return [
        f"{INDENT}@procedure",
        *signature(command.name, parameters(command), f"Procedure[{command.returns}]", ""),
        docstring(command.doc),
        *body,
    ]


def used_types(commands: Sequence[DashboardCommand[Any]]) -> dict[str, list[str]]:
    modules: dict[str, list[str]] = {}
    for command in commands:
        for annotation in (command.returns, command.argument_type):
            for word in re.findall(r"[A-Za-z_]\w*", annotation):
                if word in BUILTIN_NAMES:
                    continue
                module = TYPE_MODULES.get(word)
                if module is None:
                    raise GeneratorError(f"{command.name}: no known module for type {word!r}")
                names = modules.setdefault(module, [])
                if word not in names:
                    names.append(word)
    return modules


def imports(commands: Sequence[DashboardCommand[Any]]) -> list[str]:
    modules = used_types(commands)
    modules["urwire.dashboard.session"] = ["DashboardSession", "Procedure"]
    modules["urwire.twin"] = ["procedure"]
    lines = []
    for module in sorted(modules):
        # The formatter's order: constants, then classes, then the rest (case-sensitive).
        names = sorted(modules[module], key=lambda n: (not n.isupper(), not n[:1].isupper(), n))
        one_line = f"from {module} import {', '.join(names)}"
        if len(one_line) <= LINE_LENGTH:
            lines.append(one_line)
        else:
            lines += [f"from {module} import (", *(f"{INDENT}{n}," for n in names), ")"]
    return lines


def mixin() -> list[str]:
    lines = [
        "class DashboardCommands:",
        f'{INDENT}"""The command methods of both dashboard clients (see :mod:`urwire.twin`)."""',
        "",
        f"{INDENT}_session: DashboardSession",
        "",
        f"{INDENT}def _run(self, steps: Procedure[Any]) -> Any:",
        f"{INDENT * 2}raise NotImplementedError",
        "",
        f"{INDENT}def _act(self, steps: Procedure[Any]) -> Any:",
        f"{INDENT * 2}return self._run(steps)  # the asyncio client's: a coroutine",
    ]
    for command in COMMANDS:
        lines += ["", *method(command)]
    return lines


def render() -> str:
    lines = [
        "# Generated by tools/gen_dashboard.py from the table urwire/dashboard/commands.json.",
        "# Do not edit; change the table and run the generator again.",
        '"""Both dashboard clients\' command methods, made from one table and declared once: the',
        "blocking client runs each procedure, the asyncio one awaits it (same names, signatures",
        'and docstrings)."""',
        "",
        "from __future__ import annotations",
        "",
        "from typing import Any",
        "",
        "from urwire.dashboard import commands as cmd",
        *imports(COMMANDS),
        "",
        "",
        *mixin(),
    ]
    return "\n".join(lines) + "\n"


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description="Generate the dashboard clients' methods.")
    parser.add_argument("-o", "--output", type=Path, default=DEFAULT_OUTPUT, help="module to write")
    args = parser.parse_args(argv)
    try:
        text = render()
    except GeneratorError as exc:
        print(f"gen_dashboard: {exc}", file=sys.stderr)
        return 1
    args.output.write_text(text, encoding="utf-8", newline="\n")
    print(f"wrote {len(COMMANDS)} commands to {args.output}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
