"""The URScript being generated: lines, indentation and PolyScope's ``$ N "label"`` markers."""

from __future__ import annotations

import contextlib
from collections.abc import Iterator
from dataclasses import dataclass

from urwire.program.names import label_text

__all__ = ["LabelInfo", "Labels", "ScriptWriter", "number", "pose_literal"]


@dataclass(frozen=True, slots=True)
class LabelInfo:
    """What one ``$ N`` marker stands for: the node, its label and its place in the tree."""

    number: int
    node: str
    label: str
    place: str


def number(value: float) -> str:
    """A float as URScript takes it, exactly (``repr`` round-trips)."""
    if value != value or value in (float("inf"), float("-inf")):
        raise ValueError(f"{value} is not a finite number")
    return repr(float(value))


def pose_literal(values: tuple[float, ...] | list[float]) -> str:
    """A pose as a URScript literal, ``p[x, y, z, rx, ry, rz]``."""
    return "p[" + ", ".join(number(v) for v in values) + "]"


class Labels:
    """The label numbers of one program, shared by the writers of its parts."""

    def __init__(self) -> None:
        self.by_number: dict[int, LabelInfo] = {}

    def add(self, node: str, text: str, place: str) -> int:
        n = len(self.by_number) + 1
        self.by_number[n] = LabelInfo(n, node, text, place)
        return n


class ScriptWriter:
    """Collects script lines at the current indentation; labels are numbered in ``labels``."""

    def __init__(self, labels: Labels, depth: int = 0) -> None:
        self.lines: list[str] = []
        self.depth = depth
        self.labels = labels

    def line(self, text: str) -> None:
        self.lines.append("  " * self.depth + text if text else "")

    def raw(self, text: str) -> None:
        """A block of script inserted as it is (each line at the current indentation)."""
        for line in text.splitlines():
            self.line(line.rstrip())

    @contextlib.contextmanager
    def block(self, opener: str, closer: str = "end") -> Iterator[None]:
        self.line(opener)
        self.depth += 1
        try:
            yield
        finally:
            self.depth -= 1
            self.line(closer)

    def label(self, node: str, text: str, place: str, *extra: str) -> int:
        """Write ``$ N "text"`` for a node and remember what N stands for."""
        n = self.labels.add(node, text, place)
        extras = "".join(f' "{label_text(e)}"' for e in extra)
        self.line(f'$ {n} "{label_text(text)}"{extras}')
        return n

    def text(self) -> str:
        return "\n".join(self.lines) + "\n"
