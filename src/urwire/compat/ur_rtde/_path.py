"""ur_rtde's ``Path`` / ``PathEntry`` (for ``movePath``), turned into urwire waypoints."""

from __future__ import annotations

import enum
from collections.abc import Sequence

from urwire.control.commands import Waypoint

__all__ = ["Path", "PathEntry", "waypoints_from_rows"]


class PathEntry:
    """One move of a :class:`Path`: ``parameters`` = 6 targets, speed, acceleration, blend."""

    class eMoveType(enum.IntEnum):
        MoveJ = 0
        MoveL = 1
        MoveP = 2
        MoveC = 3

    class ePositionType(enum.IntEnum):
        PositionTcpPose = 0
        PositionJoints = 1

    # As ur_rtde's binding exports them: the members are attributes of PathEntry too.
    MoveJ, MoveL, MoveP, MoveC = eMoveType
    PositionTcpPose, PositionJoints = ePositionType

    def __init__(
        self, move_type: eMoveType, position_type: ePositionType, parameters: Sequence[float]
    ) -> None:
        self.move_type = PathEntry.eMoveType(move_type)
        self.position_type = PathEntry.ePositionType(position_type)
        self.parameters = [float(value) for value in parameters]
        if self.move_type == PathEntry.MoveC:
            raise RuntimeError("MoveC in path not supported yet")
        if len(self.parameters) != 9:
            raise ValueError(
                "a PathEntry takes 9 parameters (6 targets, speed, acceleration, blend), "
                f"not {len(self.parameters)}"
            )
        joints = self.position_type == PathEntry.PositionJoints
        if joints != (self.move_type == PathEntry.MoveJ):
            kind = self.move_type.name
            raise ValueError(
                f"urwire.compat supports {kind} with "
                f"{'joint positions' if kind == 'MoveJ' else 'TCP poses'} only "
                f"(got {self.position_type.name})"
            )

    def waypoint(self) -> Waypoint:
        target, (speed, accel, blend) = self.parameters[:6], self.parameters[6:9]
        kind = {PathEntry.MoveJ: "j", PathEntry.MoveL: "l", PathEntry.MoveP: "p"}[self.move_type]
        return Waypoint(target, kind, speed, accel, blend)  # type: ignore[arg-type]

    def toScriptCode(self) -> str:
        target, (speed, accel, blend) = self.parameters[:6], self.parameters[6:9]
        command = {PathEntry.MoveJ: "movej", PathEntry.MoveL: "movel", PathEntry.MoveP: "movep"}
        prefix = "" if self.position_type == PathEntry.PositionJoints else "p"
        values = ",".join(f"{value:g}" for value in target)
        name = command[self.move_type]
        return f"\t{name}({prefix}[{values}],a={accel:g},v={speed:g},r={blend:g})\n"


class Path:
    """An ordered list of :class:`PathEntry`, executed as one blended motion by movePath."""

    def __init__(self) -> None:
        self._entries: list[PathEntry] = []

    def addEntry(self, entry: PathEntry) -> None:
        self._entries.append(entry)

    def clear(self) -> None:
        self._entries.clear()

    def size(self) -> int:
        return len(self._entries)

    def waypoints(self) -> list[PathEntry]:
        return list(self._entries)

    def appendMovelPath(self, path: Sequence[Sequence[float]]) -> None:
        for row in path:
            self.addEntry(PathEntry(PathEntry.MoveL, PathEntry.PositionTcpPose, row))

    def appendMovejPath(self, path: Sequence[Sequence[float]]) -> None:
        for row in path:
            self.addEntry(PathEntry(PathEntry.MoveJ, PathEntry.PositionJoints, row))

    def toScriptCode(self) -> str:
        lines = [
            f"\tsignal_async_progress({index})\n{entry.toScriptCode()}"
            for index, entry in enumerate(self._entries)
        ]
        return "".join(lines)


def waypoints_from_rows(rows: Sequence[Sequence[float]], kind: str) -> list[Waypoint]:
    """moveJ(path) / moveL(path): rows of 6 targets, speed, acceleration, blend."""
    points = []
    for index, row in enumerate(rows):
        if len(row) != 9:
            raise ValueError(
                f"path row {index} has {len(row)} values; each row is 6 targets, speed, "
                "acceleration and blend (9 values)"
            )
        values = [float(value) for value in row]
        points.append(Waypoint(values[:6], kind, values[6], values[7], values[8]))  # type: ignore[arg-type]
    return points
