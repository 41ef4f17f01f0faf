"""Inverse kinematics of UR arms: closed-form branches refined by Newton steps, wrist singularity
handled, angles unwrapped within the joint limits."""

from __future__ import annotations

import inspect
import math
from collections.abc import Callable, Sequence
from typing import Any, ParamSpec, TypeVar

import numpy as np

from urwire.errors import InvalidValueError
from urwire.kinematics.forward import jacobian, tcp_or_none, tool_frame
from urwire.kinematics.models import RobotModel
from urwire.kinematics.rotations import (
    TAU,
    ZERO_POSE,
    FloatArray,
    Joints6,
    Mat3,
    Vec3,
    mat_apply,
    mat_mul,
    mat_to_rotvec,
    mat_transpose,
    rotation_angle,
    six_floats,
    split_pose,
)

_WRIST_SINGULAR = 1e-7  # |sin(q5)| below this: also try q6 from qnear (q6 is nearly free)
_WRIST_ZERO = 1e-12  # |sin(q5)| below this: q6 is free; only try q6 from qnear
_REACH_SLACK = 1e-6  # slack before a branch counts as unreachable; refinement decides
_REFINE_STEPS = 8
TRACKING_REACH = 0.1  # rad: farther than this from q, tracking is not a step along a path

P = ParamSpec("P")
R = TypeVar("R")


class _NoSolution(InvalidValueError):
    """No joint positions reach the pose (bad arguments raise a plain InvalidValueError)."""


def _same_parameters(template: Callable[P, object]) -> Callable[[Callable[..., R]], Callable[P, R]]:
    """Give a function that forwards its arguments ``template``'s parameters, for ``help()``,
    ``inspect`` and mypy alike."""

    def adopt(function: Callable[..., R]) -> Callable[P, R]:
        returns = inspect.signature(function).return_annotation
        function.__signature__ = inspect.signature(template).replace(  # type: ignore[attr-defined]
            return_annotation=returns
        )
        return function

    return adopt


def _clip(x: float) -> float:
    return -1.0 if x < -1.0 else 1.0 if x > 1.0 else x


def _free_q6(
    model: RobotModel, x6: Vec3, y6: Vec3, p5: Vec3, s1: float, c1: float, q6_near: float
) -> float | None:
    """q6 at the wrist singularity: ``q6_near`` if the arm can then reach, else the nearest q6
    that it can reach; None if no q6 works.

    With the tool axis along the shoulder axis, q6 only moves frame 4's origin on a circle of
    radius d5 around the wrist centre; the elbow must reach that point.
    """
    d1, a2, a3, _, d5, _ = model._lengths
    u5 = p5[0] * c1 + p5[1] * s1  # wrist centre in the arm plane, relative to the shoulder
    v5 = p5[2] - d1
    # Squared shoulder-to-frame-3 distance = k + 2 d5 (p sin(q6) + q cos(q6)).
    p = u5 * (x6[0] * c1 + x6[1] * s1) + v5 * x6[2]
    q = u5 * (y6[0] * c1 + y6[1] * s1) + v5 * y6[2]
    k = u5 * u5 + v5 * v5 + d5 * d5
    m = math.hypot(p, q)
    near_min = (abs(a2) - abs(a3)) ** 2
    near_max = (abs(a2) + abs(a3)) ** 2
    if m < 1e-12:
        reachable = near_min * (1 - _REACH_SLACK) <= k <= near_max * (1 + _REACH_SLACK)
        return q6_near if reachable else None
    lo = (near_min - k) / (2.0 * d5 * m)
    hi = (near_max - k) / (2.0 * d5 * m)
    if lo > 1.0 + _REACH_SLACK or hi < -1.0 - _REACH_SLACK:
        return None
    # Allowed: cos(q6 - phase) in [lo, hi], i.e. |q6 - phase| in [acos(hi), acos(lo)]. Keep
    # clear of the bounds there: they put the elbow at a singularity of its own.
    phase = math.atan2(p, q)
    least = math.acos(_clip(hi)) if hi < 1.0 else 0.0
    most = math.acos(_clip(lo)) if lo > -1.0 else math.pi
    margin = min(0.1, 0.25 * (most - least))
    if hi < 1.0:
        least += margin
    if lo > -1.0:
        most -= margin
    delta = math.remainder(q6_near - phase, TAU)
    size = min(max(abs(delta), least), most)
    return phase + math.copysign(size, delta)


def _solve_arm(
    model: RobotModel,
    p5: Vec3,
    x6: Vec3,
    y6: Vec3,
    z6: Vec3,
    base: tuple[float, float, float],
    wrist: tuple[float, float, float],
    q6: float,
) -> tuple[Joints6, Joints6] | None:
    """The elbow-up and elbow-down solutions for given q1, q5 and q6; None if out of reach."""
    d1, a2, a3, d4, d5, _ = model._lengths
    q1, s1, c1 = base
    q5, s5, c5 = wrist
    s6, c6 = math.sin(q6), math.cos(q6)
    x5 = (c6 * x6[0] - s6 * y6[0], c6 * x6[1] - s6 * y6[1], c6 * x6[2] - s6 * y6[2])
    z4 = (-s6 * x6[0] - c6 * y6[0], -s6 * x6[1] - c6 * y6[1], -s6 * x6[2] - c6 * y6[2])
    x4 = (c5 * x5[0] - s5 * z6[0], c5 * x5[1] - s5 * z6[1], c5 * x5[2] - s5 * z6[2])
    q234 = math.atan2(x4[2], x4[0] * c1 + x4[1] * s1)
    # Frame 3's origin in the arm plane, relative to the shoulder.
    u = (p5[0] - d5 * z4[0] - d4 * s1) * c1 + (p5[1] - d5 * z4[1] + d4 * c1) * s1
    v = p5[2] - d5 * z4[2] - d1
    c3 = (u * u + v * v - a2 * a2 - a3 * a3) / (2.0 * a2 * a3)
    if abs(c3) > 1.0 + _REACH_SLACK:
        return None
    acos3 = math.acos(_clip(c3))
    direction = math.atan2(v, u)
    q2 = direction - math.atan2(a3 * math.sin(acos3), a2 + a3 * math.cos(acos3))
    q2b = direction - math.atan2(-a3 * math.sin(acos3), a2 + a3 * math.cos(acos3))
    return (
        (q1, q2, acos3, q234 - q2 - acos3, q5, q6),
        (q1, q2b, -acos3, q234 - q2b + acos3, q5, q6),
    )


def _analytic(model: RobotModel, rot: Mat3, pos: Vec3, q6_free: float) -> list[list[Joints6]]:
    """Closed-form candidates for a flange pose, unwrapped, in up to 8 branches.

    Each branch lists alternatives in order of preference: near the wrist singularity a
    branch also offers a candidate with q6 taken from ``q6_free``.
    """
    d4, d6 = model._lengths[3], model._lengths[5]
    x6 = (rot[0], rot[3], rot[6])
    y6 = (rot[1], rot[4], rot[7])
    z6 = (rot[2], rot[5], rot[8])
    # Wrist centre (frame 5 origin); its offset from the arm plane is always d4.
    p5 = (pos[0] - d6 * z6[0], pos[1] - d6 * z6[1], pos[2] - d6 * z6[2])
    r = math.hypot(p5[0], p5[1])
    if r < abs(d4) * (1.0 - _REACH_SLACK):
        return []
    phi = math.atan2(p5[1], p5[0])
    psi = math.asin(_clip(d4 / r))
    out: list[list[Joints6]] = []
    for q1 in (phi + psi, phi + math.pi - psi):
        s1, c1 = math.sin(q1), math.cos(q1)
        # The shoulder axis e_w = (s1, -c1, 0) is joint 5's y axis, so z6 . e_w = cos(q5).
        c5 = z6[0] * s1 - z6[1] * c1
        x6w = x6[0] * s1 - x6[1] * c1  # cos(q6) sin(q5)
        y6w = y6[0] * s1 - y6[1] * c1  # -sin(q6) sin(q5)
        # sin(q5) from the x/y components keeps q5 and q6 consistent near the wrist singularity.
        sin5 = math.hypot(x6w, y6w)
        for s5 in (sin5, -sin5):
            q5 = math.atan2(s5, c5)
            q6_options: list[float] = []
            if sin5 >= _WRIST_ZERO:
                q6_options.append(math.atan2(-y6w / s5, x6w / s5))
            if sin5 < _WRIST_SINGULAR:
                # (Nearly) singular: q6 is (almost) free; refinement decides which candidate holds.
                free = _free_q6(model, x6, y6, p5, s1, c1, q6_free)
                if free is not None:
                    q6_options.append(free)
            pairs = [
                pair
                for q6 in q6_options
                if (pair := _solve_arm(model, p5, x6, y6, z6, (q1, s1, c1), (q5, s5, c5), q6))
            ]
            for elbow in (0, 1):
                if pairs:
                    out.append([pair[elbow] for pair in pairs])
    return out


def _errors(
    model: RobotModel, q: tuple[float, ...], rot: Mat3, pos: Vec3, tcp: tuple[float, ...] | None
) -> tuple[float, float, Mat3, Vec3]:
    r, p = tool_frame(model, q, tcp)
    dp = (pos[0] - p[0], pos[1] - p[1], pos[2] - p[2])
    err_rot = mat_mul(rot, mat_transpose(r))
    return math.sqrt(dp[0] ** 2 + dp[1] ** 2 + dp[2] ** 2), rotation_angle(err_rot), err_rot, dp


def _accept(
    model: RobotModel,
    q: tuple[float, ...],
    rot: Mat3,
    pos: Vec3,
    tcp: tuple[float, ...] | None,
    max_pos: float,
    max_rot: float,
) -> tuple[float, ...] | None:
    """``q`` itself or a Newton-refined ``q`` if it reaches the pose within the tolerances."""
    for _ in range(_REFINE_STEPS):
        e_pos, e_rot, err_rot, dp = _errors(model, q, rot, pos, tcp)
        if e_pos <= max_pos and e_rot <= max_rot:
            return q
        twist = np.array((*dp, *mat_to_rotvec(err_rot)))
        step = np.linalg.lstsq(jacobian(model, q, tcp or ZERO_POSE), twist, rcond=None)[0]
        q = tuple(float(x) for x in np.asarray(q) + step)
    e_pos, e_rot, _, _ = _errors(model, q, rot, pos, tcp)
    return q if e_pos <= max_pos and e_rot <= max_rot else None


def _near(
    model: RobotModel, q: tuple[float, ...], qnear: tuple[float, ...]
) -> tuple[float, ...] | None:
    """Each angle shifted by whole turns to be closest to ``qnear`` within the joint limits."""
    out = []
    for x, near, lo, hi in zip(q, qnear, model.joint_min, model.joint_max, strict=True):
        x += TAU * round((near - x) / TAU)
        if x > hi:
            x -= TAU * math.ceil((x - hi) / TAU)
        elif x < lo:
            x += TAU * math.ceil((lo - x) / TAU)
        if not lo <= x <= hi:
            return None
        out.append(x)
    return tuple(out)


def inverse_kinematics_all(
    model: RobotModel,
    pose: Sequence[float] | FloatArray,
    tcp_offset: Sequence[float] | FloatArray = ZERO_POSE,
    *,
    qnear: Sequence[float] | FloatArray | None = None,
    maxPositionError: float = 1e-10,  # URScript's argument name
    maxOrientationError: float = 1e-10,
) -> tuple[tuple[float, ...], ...]:
    """All distinct closed-form solutions for ``pose``, closest to ``qnear`` first.

    Each solution's angles are shifted by whole turns to be as close as possible to ``qnear``
    (default: zeros) within the joint limits. Empty when the pose is unreachable.
    """
    target = six_floats(pose, "pose")
    near = ZERO_POSE if qnear is None else six_floats(qnear, "qnear")
    tcp = tcp_or_none(tcp_offset)
    rot, pos = split_pose(target)
    if tcp is None:
        frot, fpos = rot, pos
    else:
        rt, pt = split_pose(tcp)
        frot = mat_mul(rot, mat_transpose(rt))
        x, y, z = mat_apply(frot, pt)
        fpos = (pos[0] - x, pos[1] - y, pos[2] - z)
    max_pos, max_rot = float(maxPositionError), float(maxOrientationError)
    found: list[tuple[float, ...]] = []
    for branch in _analytic(model, frot, fpos, near[5]):
        for candidate in branch:
            refined = _accept(model, candidate, rot, pos, tcp, max_pos, max_rot)
            wrapped = None if refined is None else _near(model, refined, near)
            if wrapped is not None:
                if all(math.dist(wrapped, s) > 1e-9 for s in found):
                    found.append(wrapped)
                break
    found.sort(key=lambda s: math.dist(s, near))
    return tuple(found)


def inverse_kinematics_tracking(
    model: RobotModel,
    pose: Sequence[float] | FloatArray,
    q: Sequence[float] | FloatArray,
    tcp_offset: Sequence[float] | FloatArray = ZERO_POSE,
    maxPositionError: float = 1e-10,
    maxOrientationError: float = 1e-10,
) -> tuple[float, ...]:
    """The joint positions reaching ``pose`` from ``q`` nearby: for a path followed step by step.

    Newton steps from ``q`` find the solution on ``q``'s own branch, several times cheaper than
    the eight closed-form ones; where they do not converge (far from ``q``, near a singularity,
    past a joint limit) the answer is :func:`inverse_kinematics`'s, closest to ``q``.
    """
    target = six_floats(pose, "pose")
    start = six_floats(q, "q")
    tcp = tcp_or_none(tcp_offset)
    rot, pos = split_pose(target)
    refined = _accept(
        model, start, rot, pos, tcp, float(maxPositionError), float(maxOrientationError)
    )
    if refined is not None:
        wrapped = _near(model, refined, start)
        if wrapped is not None and math.dist(wrapped, start) < TRACKING_REACH:
            return wrapped
    return inverse_kinematics(
        model, target, start, tcp_offset, maxPositionError, maxOrientationError
    )


def inverse_kinematics(
    model: RobotModel,
    pose: Sequence[float] | FloatArray,
    qnear: Sequence[float] | FloatArray | None = None,
    tcp_offset: Sequence[float] | FloatArray = ZERO_POSE,
    maxPositionError: float = 1e-10,  # URScript's argument name
    maxOrientationError: float = 1e-10,
) -> tuple[float, ...]:
    """The joint positions reaching ``pose`` closest to ``qnear`` (URScript ``get_inverse_kin``).

    Raises :class:`~urwire.errors.InvalidValueError` when no solution exists.
    """
    solutions = inverse_kinematics_all(
        model,
        pose,
        tcp_offset,
        qnear=qnear,
        maxPositionError=maxPositionError,
        maxOrientationError=maxOrientationError,
    )
    if not solutions:
        raise _NoSolution(
            f"no inverse kinematics solution for pose {list(six_floats(pose, 'pose'))}"
            f" on {model.name}"
        )
    return solutions[0]


@_same_parameters(inverse_kinematics)
def has_ik_solution(*args: Any, **kwargs: Any) -> bool:
    """Whether :func:`inverse_kinematics` would find a solution."""
    try:
        inverse_kinematics(*args, **kwargs)
    except _NoSolution:
        return False
    return True
