"""Batched simulated drawing trials: per-frame commands ``(W, F)`` -> controller -> physics, on two
backends with one API, and the drawing metrics (square closure, corners).

The label side (protocol, injected recognition errors, decoders, command latency and spurious
commands) is :mod:`humar_jax.robot.trials`; its ``(W, F)`` commands (10 Hz) drive :func:`rollout`:
frame ``f``'s command is applied at the first physics step of the frame (``NONE`` on the others;
the transitions are idempotent, so this equals holding it). Every physics step runs the closed-loop
control law of :mod:`humar_jax.robot.control` on that step's state, as :func:`control.simulate` does:
position stage (kinematics, contacts, Jacobian, bias forces), control, then the rest of the step.

Backends (``backend=``):

* ``"mjx"``: ``mujoco.mjx`` under ``jit(vmap(scan))`` over worlds (float32). One step is
  ``fwd_position`` + ``fwd_velocity`` -> :func:`control.controller_step` (``jax.numpy``) ->
  ``fwd_actuation`` + ``fwd_acceleration`` + the constraint solver + ``implicit`` (implicitfast),
  i.e. ``mjx.step`` split where C MuJoCo splits ``mj_step1`` / ``mj_step2``.
* ``"c"``: C MuJoCo (float64), one ``MjData`` per world, ``mj_step1`` -> the same control law,
  ``jit(vmap)``-ed over the worlds, once per step for all worlds -> ``mj_step2``. Why not
  ``mujoco.rollout``: it integrates open-loop control sequences; this controller needs the state's
  Jacobian and bias forces at every 2 ms step (its 4000 N/m plane servo and 80 N s/m normal
  damping), and holding the torques over a chunk of steps would change the closed loop (and its
  agreement with MJX). So the C backend pays a Python call per world and step (``mj_step1``,
  ``mj_jacSite``, copies, ``mj_step2``) plus one batched controller call per step; worlds are split
  over ``threads`` threads (MuJoCo's calls release the GIL).

Both record every ``record_every_steps`` steps: the tip (board frame), the mode, whether the board
was wiped in the interval; the contact is geometric (:func:`humar_jax.robot.ink.contact_from_height`)
on both, so their ink compares like for like. ``tests/test_robot_rollouts.py`` checks they agree.
"""

from __future__ import annotations

import dataclasses
import functools
import os
from concurrent.futures import ThreadPoolExecutor

import jax
import jax.numpy as jnp
import mujoco
import numpy as np

from humar_jax.errors import ConfigError
from humar_jax.robot import commands as cmds
from humar_jax.robot import control, ink, scene

BACKENDS = ("c", "mjx")


@dataclasses.dataclass(frozen=True)
class RolloutConfig:
    """``frame_rate_hz``: the command stream's rate; ``record_every_steps``: record interval (steps);
    ``p_start_board_m``: where the pen starts, hovering (board x, y); ``contact_threshold_m``: the
    geometric ink contact; ``threads``: C backend threads (0 = all cores; on the 2-core CPU 2 threads
    were ~10 % slower than 1 at 64-512 worlds: the per-world Python work holds the GIL)."""

    frame_rate_hz: float = 10.0
    record_every_steps: int = 5
    p_start_board_m: tuple[float, float] = (-0.075, -0.075)
    contact_threshold_m: float = ink.DEFAULT_CONTACT_THRESHOLD_M
    threads: int = 1

    def __post_init__(self):
        if not self.frame_rate_hz > 0 or int(self.record_every_steps) < 1 or self.threads < 0:
            raise ConfigError(f"RolloutConfig: need frame_rate_hz > 0, record_every_steps >= 1, threads >= 0; got "
                              f"{self.frame_rate_hz}, {self.record_every_steps}, {self.threads}")


@dataclasses.dataclass(frozen=True)
class RolloutResult:
    """``t_s (R,)`` record times; ``p_board_tip_m (W, R, 3)`` tip in board x, y and height;
    ``in_contact (W, R)`` (geometric); ``mode (W, R)`` controller state; ``wiped (W, R)`` (PEN_UP in the
    interval ending at the record); ``qpos (W, nq)``, ``qvel (W, nv)`` after the last step;
    ``backend``; ``steps`` simulated per world."""

    t_s: np.ndarray
    p_board_tip_m: np.ndarray
    in_contact: np.ndarray
    mode: np.ndarray
    wiped: np.ndarray
    qpos: np.ndarray
    qvel: np.ndarray
    backend: str
    steps: int

    def strokes(self, w: int) -> list[np.ndarray]:
        """World ``w``'s ink at the end (:func:`humar_jax.robot.ink.ink_strokes`)."""
        return ink.ink_strokes(self.p_board_tip_m[w], self.in_contact[w], self.wiped[w])


@dataclasses.dataclass(frozen=True)
class Setup:
    """What :func:`prepare` builds once: the model, the start posture's data and controller state."""

    model: mujoco.MjModel
    scene_cfg: scene.SceneConfig
    consts: control.ControllerConstants
    data0: mujoco.MjData
    state0: control.ControllerState
    ids: dict
    steps_per_frame: int
    config: RolloutConfig


def prepare(model=None, scene_cfg=None, control_cfg=None, config: RolloutConfig | None = None) -> Setup:
    """The model (default :func:`scene.load_model`), the start posture (IK) and the controller
    constants, built once; pass it to :func:`rollout` as ``setup`` to skip that work per call."""
    rcfg = RolloutConfig() if config is None else config
    scene_cfg = scene.default_config() if scene_cfg is None else scene_cfg
    control_cfg = control.default_config() if control_cfg is None else control_cfg
    model = scene.load_model(scene_cfg) if model is None else model
    dt = float(model.opt.timestep)
    spf = 1.0 / (rcfg.frame_rate_hz * dt)
    if abs(spf - round(spf)) > 1e-6:
        raise ConfigError(f"the frame period 1/{rcfg.frame_rate_hz} Hz is not a whole number of {dt} s steps")
    ids = scene.scene_ids(model)
    q0 = control.start_posture(model, scene_cfg, control_cfg, rcfg.p_start_board_m)
    consts = control.make_constants(model, scene_cfg, control_cfg, q0)
    data = mujoco.MjData(model)
    data.qpos[:model.nu] = q0
    mujoco.mj_forward(model, data)
    state0 = control.initial_state(consts, control.observe(model, data, ids["mount_site"]))
    return Setup(model, scene_cfg, consts, data, state0, ids, int(round(spf)), rcfg)


def _check_commands(commands_per_frame) -> np.ndarray:
    c = np.asarray(commands_per_frame)
    if c.ndim == 1:
        c = c[None]
    if c.ndim != 2 or c.shape[1] == 0 or not np.issubdtype(c.dtype, np.integer):
        raise ConfigError(f"commands_per_frame must be a (W, F) int array of Command codes, got shape {c.shape} "
                          f"dtype {c.dtype}")
    if c.min() < 0 or c.max() >= len(cmds.Command):
        raise ConfigError(f"commands_per_frame holds codes outside 0..{len(cmds.Command) - 1} (Command)")
    return c.astype(np.int32)


def _step_commands(c: np.ndarray, spf: int) -> np.ndarray:
    """``(W, F * spf)``: each frame's command on its first step, NONE on the rest."""
    out = np.zeros((c.shape[0], c.shape[1] * spf), np.int32)
    out[:, ::spf] = c
    return out


def rollout(commands_per_frame, backend: str = "c", model: mujoco.MjModel | None = None,
            scene_cfg: scene.SceneConfig | None = None, control_cfg: control.ControlConfig | None = None,
            config: RolloutConfig | None = None, steps: int | None = None, setup: Setup | None = None,
            devices=None) -> RolloutResult:
    """Simulate ``W`` worlds driven by ``commands_per_frame (W, F)`` (int Command codes at
    ``config.frame_rate_hz``) for ``steps`` physics steps (default: all ``F`` frames; a multiple of
    ``record_every_steps``). All worlds start at rest, hovering above ``config.p_start_board_m``.
    ``setup`` (from :func:`prepare`) replaces ``model``, ``scene_cfg``, ``control_cfg`` and ``config``.
    ``devices`` (``"mjx"`` only; :mod:`humar_jax.devices`: ``N``, ``"all"``, a Mesh; ``None``: one
    device): the worlds split over a ``"data"`` mesh, the model and start state replicated; ``W``
    is padded to a multiple of ``N`` with copies of the last world, whose results are dropped."""
    from humar_jax import devices as DV

    if backend not in BACKENDS:
        raise ConfigError(f"unknown backend {backend!r}; use one of {', '.join(BACKENDS)}")
    mesh = DV.as_mesh(devices)
    if mesh is not None and backend != "mjx":
        raise ConfigError("devices: only the mjx backend runs on several devices (the C backend steps MjData on "
                          "the host)")
    s = prepare(model, scene_cfg, control_cfg, config) if setup is None else setup
    rcfg = s.config
    c = _step_commands(_check_commands(commands_per_frame), s.steps_per_frame)
    T = c.shape[1] if steps is None else int(steps)
    rec = int(rcfg.record_every_steps)
    if not 0 < T <= c.shape[1] or T % rec:
        raise ConfigError(f"steps must be in 1..{c.shape[1]} (the commands' length) and a multiple of "
                          f"record_every_steps = {rec}, got {T}")
    if backend == "mjx":
        p_world, mode, wiped, qpos, qvel = _rollout_mjx(s, c[:, :T], rec, rcfg, mesh)
    else:
        p_world, mode, wiped, qpos, qvel = _rollout_c(s, c[:, :T], rec, rcfg)
    p_board = scene.board_from_world(p_world, s.scene_cfg)
    dt = float(s.model.opt.timestep)
    return RolloutResult(t_s=np.arange(0, T, rec) * dt, p_board_tip_m=p_board,
                         in_contact=ink.contact_from_height(p_board[..., 2], rcfg.contact_threshold_m),
                         mode=mode, wiped=wiped, qpos=qpos, qvel=qvel, backend=backend, steps=T)


def _jconsts(consts):
    return jax.tree.map(jnp.asarray, consts)


def _batched_state(state0, W):
    return jax.tree.map(lambda x: jnp.broadcast_to(jnp.asarray(x), (W, *np.shape(x))), state0)


@jax.jit
def _control_batch(consts, state, command, obs):
    return jax.vmap(lambda s, c, o: control.controller_step(consts, s, c, o, xp=jnp))(state, command, obs)


def _rollout_c(s: Setup, c: np.ndarray, rec: int, rcfg: RolloutConfig):
    m, n = s.model, s.model.nu
    W, T = c.shape
    datas = [mujoco.MjData(m) for _ in range(W)]
    for d in datas:
        mujoco.mj_copyData(d, m, s.data0)
    consts, state = _jconsts(s.consts), _batched_state(s.state0, W)
    sid, tid = s.ids["mount_site"], s.ids["tip_site"]
    qpos, qvel, bias = np.zeros((W, n)), np.zeros((W, n)), np.zeros((W, n))
    pm, Rm = np.zeros((W, 3)), np.zeros((W, 3, 3))
    jacp, jacr = np.zeros((W, 3, m.nv)), np.zeros((W, 3, m.nv))
    R = T // rec
    p_tip, mode_out, wiped_out = np.zeros((W, R, 3)), np.zeros((W, R), np.int32), np.zeros((W, R), bool)
    threads = rcfg.threads or os.cpu_count() or 1
    chunks = [range(i, W, threads) for i in range(min(threads, W))]
    pool = ThreadPoolExecutor(len(chunks)) if len(chunks) > 1 else None

    def first_half(ws, k):
        for w in ws:
            d = datas[w]
            mujoco.mj_step1(m, d)
            qpos[w], qvel[w], bias[w] = d.qpos[:n], d.qvel[:n], d.qfrc_bias[:n]
            pm[w], Rm[w] = d.site_xpos[sid], d.site_xmat[sid].reshape(3, 3)
            mujoco.mj_jacSite(m, d, jacp[w], jacr[w], sid)
            if k % rec == 0:
                p_tip[w, k // rec] = d.site_xpos[tid]

    def second_half(ws, u):
        for w in ws:
            datas[w].ctrl[:] = u[w]
            mujoco.mj_step2(m, datas[w])

    def each(fn, *args):
        if pool is None:
            fn(chunks[0], *args)
        else:
            list(pool.map(lambda ws: fn(ws, *args), chunks))

    try:
        wiped_acc = np.zeros(W, bool)
        for k in range(T):
            each(first_half, k)
            obs = control.Observation(qpos, qvel, bias, pm, Rm, jacp[:, :, :n], jacr[:, :, :n])
            u, state = _control_batch(consts, state, c[:, k], obs)
            each(second_half, np.asarray(u, np.float64))
            wiped_acc |= np.asarray(state.wiped)
            if (k + 1) % rec == 0:
                mode_out[:, k // rec], wiped_out[:, k // rec] = np.asarray(state.mode), wiped_acc
                wiped_acc[:] = False
    finally:
        if pool is not None:
            pool.shutdown()
    return (p_tip, mode_out, wiped_out, np.stack([d.qpos.copy() for d in datas]),
            np.stack([d.qvel.copy() for d in datas]))


def _mjx_step(mx, consts, dx, st, cmd, sid: int, bid: int, tid: int, n: int):
    from mujoco import mjx
    from mujoco.mjx._src import solver as mjx_solver  # the constraint solve of mjx.forward (no public name)

    dx = mjx.fwd_velocity(mx, mjx.fwd_position(mx, dx))
    jp, jr = mjx.jac(mx, dx, dx.site_xpos[sid], bid)
    obs = control.Observation(dx.qpos[:n], dx.qvel[:n], dx.qfrc_bias[:n], dx.site_xpos[sid],
                              dx.site_xmat[sid].reshape(3, 3), jp[:n].T, jr[:n].T)
    u, st = control.controller_step(consts, st, cmd, obs, xp=jnp)
    tip = dx.site_xpos[tid]
    dx = mjx.fwd_acceleration(mx, mjx.fwd_actuation(mx, dx.replace(ctrl=u)))
    dx = mjx_solver.solve(mx, dx)
    return mjx.implicit(mx, dx), st, tip


@functools.partial(jax.jit, static_argnames=("rec", "sid", "bid", "tid", "n"))
def _mjx_worlds(mx, dx0, consts, state0, c, rec: int, sid: int, bid: int, tid: int, n: int):
    """``c (W, T)`` step commands -> per-record tip, mode, wiped and the final qpos, qvel (jit cache
    reused across calls of the same shapes)."""
    T = c.shape[1]

    def world(cw):
        def inner(carry, cmd):
            dx, st, wiped, tip = carry
            dx, st, t = _mjx_step(mx, consts, dx, st, cmd, sid, bid, tid, n)
            return (dx, st, wiped | st.wiped, jnp.where(jnp.isnan(tip[0]), t, tip)), None

        def outer(carry, cmds_rec):
            dx, st = carry
            nan3 = jnp.full(3, jnp.nan, jnp.float32)
            (dx, st, wiped, tip), _ = jax.lax.scan(inner, (dx, st, jnp.bool_(False), nan3), cmds_rec)
            return (dx, st), (tip, st.mode, wiped)

        (dx, _), (tip, mode, wiped) = jax.lax.scan(outer, (dx0, state0), cw.reshape(T // rec, rec))
        return tip, mode, wiped, dx.qpos, dx.qvel

    return jax.vmap(world)(c)


def _rollout_mjx(s: Setup, c: np.ndarray, rec: int, rcfg: RolloutConfig, mesh=None):
    from mujoco import mjx

    from humar_jax import devices as DV

    m = s.model
    if m.opt.integrator != mujoco.mjtIntegrator.mjINT_IMPLICITFAST:
        raise ConfigError("the MJX backend steps implicitfast models (scene.load_model's)")
    sid = s.ids["mount_site"]
    shared = (mjx.put_model(m), mjx.put_data(m, s.data0), _jconsts(s.consts), jax.tree.map(jnp.asarray, s.state0))
    W = c.shape[0]
    if mesh is None:
        cmds_ = jnp.asarray(c)
    else:  # worlds over the mesh, everything else whole on every device
        c, W = DV.pad_to_multiple(c, mesh.devices.size)
        shared, cmds_ = DV.replicate(shared, mesh), DV.shard_leading(c, mesh)
    out = _mjx_worlds(*shared, cmds_, rec=rec, sid=sid, bid=int(m.site_bodyid[sid]), tid=s.ids["tip_site"], n=m.nu)
    return tuple(np.asarray(x)[:W] for x in out)


def square_metrics(result: RolloutResult, commands_per_frame, side_m: float, frame_rate_hz: float = 10.0) -> dict:
    """Drawing metrics per world from the first frames emitting RIGHT, FORWARD, LEFT, BACKWARD, PAUSE
    (the square's start and its four corners, in that order, each after the previous) and the
    square's side ``side_m`` (``speed x side duration``): ``closure_m (W,)`` = distance from the pen
    at the PAUSE to where RIGHT started; ``corner_m (W,)`` = mean distance of the pen at the four
    corner commands from the ideal square anchored at the start (NaN where the square was not drawn:
    a command missing, no PEN_DOWN before RIGHT, or a PEN_UP between them and the PAUSE).
    Positions are the tip's, in the board plane, at the record nearest each command frame."""
    c = _check_commands(commands_per_frame)
    order = [cmds.Command.RIGHT, cmds.Command.FORWARD, cmds.Command.LEFT, cmds.Command.BACKWARD, cmds.Command.PAUSE]
    ideal = side_m * np.array([[0, 0], [1, 0], [1, 1], [0, 1], [0, 0]], float)
    W = c.shape[0]
    closure, corner = np.full(W, np.nan), np.full(W, np.nan)
    t_rec = result.t_s
    for w in range(W):
        frames, f0 = [], 0
        for cmd in order:
            hit = np.flatnonzero(c[w, f0:] == cmd)
            if hit.size == 0:
                break
            f0 = f0 + int(hit[0])
            frames.append(f0)
        downs = np.flatnonzero(c[w] == cmds.Command.PEN_DOWN)
        ups = np.flatnonzero(c[w] == cmds.Command.PEN_UP)
        if (len(frames) < len(order) or f0 / frame_rate_hz > t_rec[-1] or not (downs < frames[0]).any()
                or ((ups > downs[downs < frames[0]].max()) & (ups <= frames[-1])).any()):
            continue  # not drawn: a command missing, no pen down before RIGHT, or a PEN_UP while drawing
        k = np.searchsorted(t_rec, np.asarray(frames) / frame_rate_hz - 1e-9).clip(0, t_rec.size - 1)
        p = result.p_board_tip_m[w, k, :2]
        closure[w] = np.linalg.norm(p[-1] - p[0])
        corner[w] = np.mean(np.linalg.norm(p[1:] - (p[0] + ideal[1:]), axis=1))
    return {"closure_m": closure, "corner_m": corner}
