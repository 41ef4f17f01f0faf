"""Motion builtins: ``movej``/``movel``/``movep``/``movec``, speed, servo and stop commands,
``sync`` and ``sleep``.

Motion commands hand motions to the arm's :class:`~urwire.sim.motion.MotionController` and
consume at least one control step, as on the controller, so a loop of them never spins
without time passing.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from urwire import kinematics
from urwire.sim.motion import (
    CircularMove,
    JointMove,
    JointServo,
    JointSpeed,
    JointStop,
    LinearMove,
    Motion,
    MotionState,
    PathLimits,
    PathMotion,
    StateMotion,
    Target,
    ToolServo,
    ToolSpeed,
    ToolStop,
)
from urwire.sim.urscript.builtins.registry import (
    BuiltinError,
    Steps,
    _bool,
    _builtin,
    _finite,
    _int,
    _non_negative,
    _positive,
    _target,
    _vector,
)
from urwire.sim.urscript.context import ScriptContext

# -- who commands the arm ----------------------------------------------------------------------

OTHER_THREAD_IN_CONTROL = "another thread is already controlling the robot"


def _claim(ctx: ScriptContext) -> None:
    """The calling thread takes command of the arm.

    As on the controller, two threads cannot command motion at once: while a live thread is
    inside a motion command whose motion is still in charge (a move under way, or a servo or
    speed call within its time), a motion command from another thread is a runtime error and
    the program stops. Kill that thread (or let its call return) first. Once the call has
    returned, another thread may take the arm over, as a stop after a streamed ``speedl`` does.
    """
    me = ctx.current_thread
    owner = ctx.motion_owner
    if (
        owner is not None
        and me is not None
        and owner is not me
        and not getattr(owner, "done", True)
        and ctx.motion_call_open
        and ctx.motion.busy
    ):
        name = getattr(owner, "name", "?")
        raise BuiltinError(f"{OTHER_THREAD_IN_CONTROL} (thread {name}): two threads cannot "
                           "command motion at once")  # fmt: skip
    ctx.motion_owner = me
    ctx.motion_call_open = True


def _release(ctx: ScriptContext) -> None:
    """The calling thread's motion command has returned (or was ended)."""
    if ctx.motion_owner is ctx.current_thread:
        ctx.motion_call_open = False


# -- waiting for motions -----------------------------------------------------------------------


def _wait_path(ctx: ScriptContext, motion: PathMotion) -> Steps:
    """Consume steps until the move is done, blending into a successor, or in its blend zone.

    After a protective stop or another loss of motion the move is restarted towards its target
    as soon as the arm can move again (the program resumes where it was).
    """
    _claim(ctx)
    ctx.motion.submit(motion)
    try:
        while True:
            yield
            state = motion.state
            if state is MotionState.FAILED:
                raise BuiltinError(motion.error or "the motion failed")
            if state in (MotionState.DONE, MotionState.BLENDING, MotionState.SUPERSEDED):
                return
            if (
                state is MotionState.ACTIVE
                and motion.blend_radius > 0.0
                and (motion.finished or motion.remaining_distance() <= motion.blend_radius)
            ):
                return
            if state is MotionState.ABORTED and ctx.robot.can_move:
                motion = motion.copy()
                ctx.motion.submit(motion)
    finally:
        _release(ctx)


def _run_state(
    ctx: ScriptContext,
    motion: StateMotion,
    steps: int | None,
    until: Callable[[Motion], bool] | None = None,
) -> Steps:
    """Consume ``steps`` steps (or until ``until`` holds) with a state motion in charge."""
    _claim(ctx)
    handle = ctx.motion.submit(motion)
    count = 0
    try:
        while True:
            yield
            count += 1
            if handle.state is MotionState.FAILED:
                raise BuiltinError(handle.error or "the motion failed")
            if handle.state is not MotionState.ACTIVE:
                return
            if steps is not None and count >= steps:
                return
            if until is not None and until(handle):
                return
    finally:
        _release(ctx)
        if isinstance(handle, StateMotion):
            handle.release()


def _wait_stop(ctx: ScriptContext, motion: StateMotion) -> Steps:
    _claim(ctx)
    handle = ctx.motion.replace(motion)
    try:
        while True:
            yield
            if handle.state is MotionState.FAILED:
                raise BuiltinError(handle.error or "the motion failed")
            if handle.state is not MotionState.ACTIVE:
                return
    finally:
        _release(ctx)


# -- motion ------------------------------------------------------------------------------------


def _move_args(a: Any, v: Any, t: Any, r: Any) -> tuple[float, float, float, float]:
    return (
        _positive(a, "a"),
        _positive(v, "v"),
        _non_negative(t, "t"),
        _non_negative(r, "r"),
    )


def _goal(value: Any, arg: str) -> Target:
    """A move's target from its URScript argument: a pose, or joint positions."""
    values, is_a_pose = _target(value, arg)
    return Target(values, joints=not is_a_pose)


def _move(
    ctx: ScriptContext, move: type[JointMove | LinearMove], target: Target, limits: PathLimits
) -> Steps:
    """Submit a ``movej`` or ``movel`` and wait for it (see :func:`_wait_path`)."""
    yield from _wait_path(ctx, move(ctx.model, target, limits, ctx.tcp))


@_builtin("movej", "q", ("a", 1.4), ("v", 1.05), ("t", 0.0), ("r", 0.0), blocking=True)
def movej(ctx: ScriptContext, q: Any, a: Any, v: Any, t: Any, r: Any) -> Steps:
    """Move linearly in joint space; a pose target is reached through inverse kinematics."""
    yield from _move(ctx, JointMove, _goal(q, "q"), PathLimits(*_move_args(a, v, t, r)))


@_builtin("movel", "pose", ("a", 1.2), ("v", 0.25), ("t", 0.0), ("r", 0.0), blocking=True)
def movel(ctx: ScriptContext, pose: Any, a: Any, v: Any, t: Any, r: Any) -> Steps:
    """Move linearly in tool space; joint positions are turned into a pose by forward kinematics."""
    yield from _move(ctx, LinearMove, _goal(pose, "pose"), PathLimits(*_move_args(a, v, t, r)))


@_builtin("movep", "pose", ("a", 1.2), ("v", 0.25), ("r", 0.0), blocking=True)
def movep(ctx: ScriptContext, pose: Any, a: Any, v: Any, r: Any) -> Steps:
    """Process move: linear in tool space, blending into the next move."""
    target = _goal(pose, "pose")
    limits = PathLimits(*_move_args(a, v, 0.0, r))
    yield from _wait_path(ctx, LinearMove(ctx.model, target, limits, ctx.tcp, process=True))


@_builtin(
    "movec", "pose_via", "pose_to", ("a", 1.2), ("v", 0.25), ("r", 0.0), ("mode", 0),
    blocking=True,
)  # fmt: skip
def movec(
    ctx: ScriptContext, pose_via: Any, pose_to: Any, a: Any, v: Any, r: Any, mode: Any
) -> Steps:
    """Move on the circular arc from the current pose through ``pose_via`` to ``pose_to``."""
    via = _goal(pose_via, "pose_via")
    to = _goal(pose_to, "pose_to")
    limits = PathLimits(*_move_args(a, v, 0.0, r))
    kind = _int(mode, "mode")
    if kind not in (0, 1):
        raise BuiltinError(f"mode must be 0 (unconstrained) or 1 (fixed), not {kind}")
    yield from _wait_path(ctx, CircularMove(ctx.model, via, to, limits, kind, ctx.tcp))


def _reached(motion: Motion) -> bool:
    return bool(getattr(motion, "reached", False))


@_builtin("speedj", "qd", "a", ("t", None), blocking=True)
def speedj(ctx: ScriptContext, qd: Any, a: Any, t: Any) -> Steps:
    """Accelerate to joint speeds ``qd`` and hold them; return after ``t`` or once reached."""
    speeds = _vector(qd, 6, "qd")
    acc = _positive(a, "a")
    steps = None if t is None else ctx.steps(_non_negative(t, "t"))
    motion = JointSpeed(ctx.model, speeds, acc)
    yield from _run_state(ctx, motion, steps, None if steps is not None else _reached)


@_builtin("speedl", "xd", "a", ("t", None), ("aRot", None), blocking=True)
def speedl(ctx: ScriptContext, xd: Any, a: Any, t: Any, a_rot: Any) -> Steps:
    """Accelerate to the tool speed ``xd`` (base frame) and hold it."""
    twist = _vector(xd, 6, "xd")
    acc = _positive(a, "a")
    acc_rot = acc if a_rot is None else _positive(a_rot, "aRot")
    steps = None if t is None else ctx.steps(_non_negative(t, "t"))
    motion = ToolSpeed(ctx.model, twist, acc, acc_rot, ctx.tcp)
    yield from _run_state(ctx, motion, steps, None if steps is not None else _reached)


@_builtin(
    "servoj", "q", ("a", 0.0), ("v", 0.0), ("t", 0.002), ("lookahead_time", 0.1), ("gain", 300),
    blocking=True,
)  # fmt: skip
def servoj(
    ctx: ScriptContext, q: Any, a: Any, v: Any, t: Any, lookahead_time: Any, gain: Any
) -> Steps:
    """Track the joint target ``q`` for ``t`` seconds (``a`` and ``v`` are not used)."""
    target = _vector(q, 6, "q")
    _finite(a, "a")
    _finite(v, "v")
    time = _positive(t, "t")
    motion = JointServo(
        ctx.model, target, time, _positive(lookahead_time, "lookahead_time"),
        _positive(gain, "gain"),
    )  # fmt: skip
    yield from _run_state(ctx, motion, ctx.steps(time))


@_builtin("servoc", "pose", ("a", 1.2), ("v", 0.25), ("r", 0.0), blocking=True)
def servoc(ctx: ScriptContext, pose: Any, a: Any, v: Any, r: Any) -> Steps:
    """Head for the TCP pose in tool space (one step per call; the arm keeps heading there)."""
    values, is_a_pose = _target(pose, "pose")
    if not is_a_pose:
        values = kinematics.forward_kinematics(ctx.model, values, ctx.tcp)
    acc, speed, _, _ = _move_args(a, v, 0.0, r)
    yield from _run_state(ctx, ToolServo(ctx.model, values, acc, speed, ctx.tcp), 1)


@_builtin("stopj", "a", blocking=True)
def stopj(ctx: ScriptContext, a: Any) -> Steps:
    """Decelerate the joints linearly to zero speed (leading axis with ``a``)."""
    yield from _wait_stop(ctx, JointStop(ctx.model, _positive(a, "a")))


@_builtin("stopl", "a", ("aRot", None), blocking=True)
def stopl(ctx: ScriptContext, a: Any, a_rot: Any) -> Steps:
    """Decelerate the tool linearly to zero speed."""
    acc = _positive(a, "a")
    acc_rot = acc if a_rot is None else _positive(a_rot, "aRot")
    yield from _wait_stop(ctx, ToolStop(ctx.model, acc, acc_rot, ctx.tcp))


@_builtin("sync", blocking=True)
def sync(ctx: ScriptContext) -> Steps:
    """Use up the rest of this control step."""
    yield


@_builtin("sleep", "t", blocking=True)
def sleep(ctx: ScriptContext, t: Any) -> Steps:
    """Wait ``t`` seconds (at least one control step)."""
    for _ in range(ctx.steps(_non_negative(t, "t"))):
        yield


@_builtin("is_steady")
def is_steady(ctx: ScriptContext) -> bool:
    return ctx.motion.steady


@_builtin("get_steptime")
def get_steptime(ctx: ScriptContext) -> float:
    return ctx.period


# -- optimove: time-optimal moves with speed and acceleration as fractions --------------------

OPTIMOVE_TOOL_SPEED = 1.0  # m/s at v=1 (the simulator's stand-in for the arm's own limit)
OPTIMOVE_TOOL_ACCELERATION = 5.0  # m/s^2 at a=1


def _fraction(value: Any, arg: str) -> float:
    number = _finite(value, arg)
    if not 0.0 < number <= 1.0:
        raise BuiltinError(f"{arg} must be a fraction in (0, 1], not {number}")
    return number


@_builtin("optimovej", "q", ("a", 0.3), ("v", 0.3), ("r", 0.0), blocking=True)
def optimovej(ctx: ScriptContext, q: Any, a: Any, v: Any, r: Any) -> Steps:
    """``movej`` at fractions ``a`` and ``v`` of the joints' own acceleration and speed limits."""
    target = _goal(q, "q")
    model = ctx.model
    speed = _fraction(v, "v") * min(model.max_joint_speed)
    acc = _fraction(a, "a") * min(model.max_joint_acceleration)
    yield from _move(ctx, JointMove, target, PathLimits(acc, speed, 0.0, _non_negative(r, "r")))


@_builtin("optimovel", "pose", ("a", 0.3), ("v", 0.3), ("r", 0.0), blocking=True)
def optimovel(ctx: ScriptContext, pose: Any, a: Any, v: Any, r: Any) -> Steps:
    """``movel`` at fractions ``a`` and ``v`` of the tool's acceleration and speed limits."""
    target = _goal(pose, "pose")
    speed = _fraction(v, "v") * OPTIMOVE_TOOL_SPEED
    acc = _fraction(a, "a") * OPTIMOVE_TOOL_ACCELERATION
    yield from _move(ctx, LinearMove, target, PathLimits(acc, speed, 0.0, _non_negative(r, "r")))


# -- direct torque control (5.23+) ------------------------------------------------------------

DIRECT_TORQUE_SINCE = (5, 23)
_HOLD_ACCELERATION = 40.0  # rad/s^2: how hard the held arm stops if it was moving


@_builtin(
    "direct_torque", "torque", ("friction_comp", True), ("viscous_scale", None),
    ("coulomb_scale", None),
    blocking=True,
)  # fmt: skip
def direct_torque(
    ctx: ScriptContext, torque: Any, friction_comp: Any, viscous_scale: Any, coulomb_scale: Any
) -> Steps:
    """Command joint torques for one control step.

    The simulated arm has no dynamics model that torques could drive: it records the command
    (``robot.commanded_torque``) and holds its position, as URSim does.
    """
    version = ctx.robot.version
    if version.major == 5 and (version.major, version.minor) < DIRECT_TORQUE_SINCE:
        raise BuiltinError(f"direct_torque needs software 5.23 or later (this is {version})")
    values = _vector(torque, 6, "torque")
    _bool(friction_comp, "friction_comp")
    for scale, arg in ((viscous_scale, "viscous_scale"), (coulomb_scale, "coulomb_scale")):
        if scale is not None and any(not 0.0 <= s <= 1.0 for s in _vector(scale, 6, arg)):
            raise BuiltinError(f"{arg} must hold six fractions in [0, 1]")
    ctx.robot.commanded_torque = values
    hold = JointSpeed(ctx.model, (0.0,) * 6, _HOLD_ACCELERATION)
    yield from _run_state(ctx, hold, 1)
