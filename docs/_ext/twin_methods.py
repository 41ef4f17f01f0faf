"""Docs-build extension: a twin command made from a table (``name = Preset(...)``) shows as a
method, with the signature and docstring ``help()`` gives, not as a class attribute.

The reference is read from the source without running it, so such a command would otherwise
render as ``name = Preset(...)``; this looks the class up in the loaded package instead.
"""

from __future__ import annotations

import importlib
import inspect
from typing import Any

import griffe

from urwire.twin import Declared

_KINDS = {
    inspect.Parameter.POSITIONAL_ONLY: griffe.ParameterKind.positional_only,
    inspect.Parameter.POSITIONAL_OR_KEYWORD: griffe.ParameterKind.positional_or_keyword,
    inspect.Parameter.VAR_POSITIONAL: griffe.ParameterKind.var_positional,
    inspect.Parameter.KEYWORD_ONLY: griffe.ParameterKind.keyword_only,
    inspect.Parameter.VAR_KEYWORD: griffe.ParameterKind.var_keyword,
}


def _text(value: Any) -> str | None:
    return None if value is inspect.Parameter.empty else str(value)


def _method(attribute: griffe.Attribute, declared: Declared[Any, Any, Any]) -> griffe.Function:
    signature = inspect.signature(declared.declaration)
    parameters = griffe.Parameters(
        *(
            griffe.Parameter(
                name,
                annotation=_text(parameter.annotation),
                kind=_KINDS[parameter.kind],
                default=None if parameter.default is parameter.empty else repr(parameter.default),
            )
            for name, parameter in signature.parameters.items()
        )
    )
    method = griffe.Function(
        attribute.name,
        lineno=attribute.lineno,
        endlineno=attribute.endlineno,
        parameters=parameters,
        returns=_text(signature.return_annotation),
    )
    doc = inspect.getdoc(declared.declaration)
    if doc:
        method.docstring = griffe.Docstring(doc, parent=method)
    return method


def _classes(obj: griffe.Object) -> list[griffe.Class]:
    found = [obj] if isinstance(obj, griffe.Class) else []
    for member in obj.members.values():
        if not isinstance(member, griffe.Alias):
            found += _classes(member)
    return found


class TwinMethods(griffe.Extension):
    """Render every :class:`urwire.twin.Declared` class attribute as the method it becomes."""

    def on_package(self, *, pkg: griffe.Module, **kwargs: Any) -> None:
        for cls in _classes(pkg):
            runtime: Any = importlib.import_module(cls.module.path)
            for part in cls.path[len(cls.module.path) + 1 :].split("."):
                runtime = getattr(runtime, part, None)
            if not isinstance(runtime, type):
                continue
            for name, member in list(cls.members.items()):
                if not isinstance(member, griffe.Attribute):
                    continue
                value = inspect.getattr_static(runtime, name, None)
                if isinstance(value, Declared):
                    cls.set_member(name, _method(member, value))
