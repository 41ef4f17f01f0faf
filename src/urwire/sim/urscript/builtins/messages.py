"""Messages to the operator: ``textmsg`` and ``popup``."""

from __future__ import annotations

from typing import Any

from urwire.sim.urscript.builtins.registry import _bool, _builtin
from urwire.sim.urscript.builtins.strings import format_value
from urwire.sim.urscript.context import MessageKind, ScriptContext, ScriptMessage


@_builtin("textmsg", "s1", ("s2", ""))
def textmsg(ctx: ScriptContext, s1: Any, s2: Any) -> None:
    ctx.message(ScriptMessage(format_value(s1) + format_value(s2)))


@_builtin(
    "popup", "s", ("title", "Popup"), ("warning", False), ("error", False), ("blocking", False)
)
def popup(ctx: ScriptContext, s: Any, title: Any, warning: Any, error: Any, blocking: Any) -> None:
    text = format_value(s)
    kind: MessageKind = "popup"
    if _bool(error, "error"):
        kind = "error"
    elif _bool(warning, "warning"):
        kind = "warning"
    ctx.robot.popup_text = text
    ctx.message(ScriptMessage(text, format_value(title), kind, _bool(blocking, "blocking")))
