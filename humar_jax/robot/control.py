"""The pen controller: force-bounded position control normal to the board, velocity control in it.

Control law (every physics step, joint torques ``tau (7,)`` for the arm's torque motors of
:mod:`humar_jax.robot.scene`; frames as defined there; ``R = R_world_board``). The controlled point
is the ``pen_mount`` site (where the tip is with the spring-loaded pen fully out; rigid on the
flange), its height above the board ``h``; the arm's seven joints are ``q``, the pen's slide is
passive and not read:

1. **Command -> state**: ``mode' = transitions[mode, command]`` (:mod:`humar_jax.robot.commands`).
2. **In-plane reference** (velocity control): ``p_ref' = clip(p_ref + speed * dir(mode') * dt,
   workspace)``, ``v_ref = (p_ref' - p_ref) / dt``: the reference moves at ``speed_m_s`` along the
   state's board direction and stops at the workspace rectangle's edges (so does the pen).
3. **Normal reference** (position control): the height target is ``-press_depth_m`` (behind the
   surface: the pen is pushed into its holder by about that much) with the pen down,
   ``+hover_height_m`` with it up; ``h_ref`` ramps towards it at ``approach_speed_m_s`` (a gentle
   touch-down).
4. **Tip wrench** (board frame, Cartesian impedance): ``F_xy = kp_plane (p_ref' - p_xy) + kd_plane
   (v_ref - v_xy)``; ``F_n = clip(kp_normal (h_ref - h) + kd_normal (dh_ref - v_n), -press_force_n,
   max_lift_force_n)``. In contact the pen's spring (``k_s``) and this normal servo (``kp_normal``) are
   in series: at rest the pen presses with ``F = pen_preload + k_s c`` (+ the pen's weight), ``c`` the
   spring's compression, ``c = (kp (press_depth - p) - pen_preload) / (k_s + kp)``, ``p`` the tip's
   soft-contact penetration (~0.7 mm); 2.7 N with the defaults (docs/robot.md). The clip bounds what
   the arm can push with, ``press_force_n`` (8 N), even on the holder's end stop. The tilt moment
   ``M = kp_tilt (z_mount x z_des) - kd_tilt w_perp`` keeps the pen axis on the board normal
   (``z_des = -z_board``); its rotation about its own axis is left to the posture term.
5. **Torques**: ``tau = Jp^T R F + Jr^T M + N (kp_posture (q_nom - q) - kd_posture qdot) + qfrc_bias``
   with ``Jp, Jr (3, 7)`` the mount site's Jacobians (``mj_jacSite``, the arm's columns),
   ``N = I - J^T (J J^T + lam I)^-1 J`` the (damped, static) null-space projector of the 5-D task
   ``J = [Jp; (I - z z^T) Jr]``, ``qfrc_bias`` MuJoCo's gravity + Coriolis torques (arm dofs);
   clipped to the actuators' ``ctrlrange``. ``q_nom`` is the start posture.

Purity / MJX: :func:`controller_step` is a pure function of ``(ControllerConstants, ControllerState,
command, Observation)``, all arrays, with no MuJoCo call; ``xp`` selects the array module (``numpy``
for the C MuJoCo loop, ``jax.numpy`` under ``jit``/``vmap``; the constants and state are pytrees).
The only MuJoCo-specific part is :func:`observe` (C MuJoCo: ``site_xpos``/``site_xmat``,
``mj_jacSite``, ``qfrc_bias`` after ``mj_step1``); an MJX port needs the same seven arrays from
``mjx.Data`` (``qpos``, ``qvel``, ``qfrc_bias``, ``site_xpos``, ``site_xmat``, and ``mjx``'s ``jac``
at the mount site), sliced to the arm's dofs.
"""

from __future__ import annotations

import dataclasses
from typing import NamedTuple

import jax
import mujoco
import numpy as np

from humar_jax.errors import ConfigError
from humar_jax.robot import commands as cmds
from humar_jax.robot import ink, scene


@dataclasses.dataclass(frozen=True)
class ControlConfig:
    """Controller settings (SI units in the names). ``workspace_board_m``: ``(x_min, x_max, y_min,
    y_max)`` of the rectangle the pen may move in, board frame. ``q_seed_rad``: the IK seed of the
    start posture (elbow up, pen down for the default board)."""

    speed_m_s: float = 0.05
    workspace_board_m: tuple[float, float, float, float] = (-0.15, 0.15, -0.12, 0.12)
    press_force_n: float = 8.0
    press_depth_m: float = 0.006
    hover_height_m: float = 0.02
    approach_speed_m_s: float = 0.05
    max_lift_force_n: float = 30.0
    kp_plane_n_m: float = 4000.0
    kd_plane_n_s_m: float = 120.0
    kp_normal_n_m: float = 2000.0
    kd_normal_n_s_m: float = 80.0
    kp_tilt_nm_rad: float = 60.0
    kd_tilt_nm_s_rad: float = 4.0
    kp_posture_nm_rad: float = 10.0
    kd_posture_nm_s_rad: float = 1.0
    nullspace_damping: float = 1e-4
    q_seed_rad: tuple[float, ...] = (0.0, 0.5, 0.0, -1.5, 0.0, 1.0, 0.0)

    def __post_init__(self):
        x0, x1, y0, y1 = self.workspace_board_m
        if not (x0 < x1 and y0 < y1):
            raise ConfigError(f"ControlConfig.workspace_board_m must be (x_min, x_max, y_min, y_max) with min < max, "
                              f"got {self.workspace_board_m}")
        for f in dataclasses.fields(self):
            v = getattr(self, f.name)
            if f.name not in ("workspace_board_m", "q_seed_rad") and not v > 0:
                raise ConfigError(f"ControlConfig.{f.name} must be > 0, got {v}")
        if self.speed_m_s > 0.5:
            raise ConfigError(f"ControlConfig.speed_m_s = {self.speed_m_s} m/s is too fast for pen drawing; use <= 0.5")


def default_config() -> ControlConfig:
    return ControlConfig()


@jax.tree_util.register_dataclass
@dataclasses.dataclass(frozen=True)
class ControllerConstants:
    """Everything the control law needs that does not change during a run (arrays; a pytree).
    Shapes: ``R_world_board (3, 3)``, ``p_world_board_m (3,)``, ``workspace_board_m (4,)``,
    ``q_nominal_rad (7,)``, ``ctrl_min/ctrl_max (7,)``, ``transitions (S, C)``,
    ``state_direction (S, 2)``, ``state_pen_down (S,)``; gains and ``dt_s`` scalars."""

    R_world_board: np.ndarray
    p_world_board_m: np.ndarray
    workspace_board_m: np.ndarray
    q_nominal_rad: np.ndarray
    ctrl_min: np.ndarray
    ctrl_max: np.ndarray
    transitions: np.ndarray
    state_direction: np.ndarray
    state_pen_down: np.ndarray
    dt_s: float
    speed_m_s: float
    press_force_n: float
    press_depth_m: float
    hover_height_m: float
    approach_speed_m_s: float
    max_lift_force_n: float
    kp_plane_n_m: float
    kd_plane_n_s_m: float
    kp_normal_n_m: float
    kd_normal_n_s_m: float
    kp_tilt_nm_rad: float
    kd_tilt_nm_s_rad: float
    kp_posture_nm_rad: float
    kd_posture_nm_s_rad: float
    nullspace_damping: float


@jax.tree_util.register_dataclass
@dataclasses.dataclass(frozen=True)
class ControllerState:
    """``mode`` (int, a :class:`~humar_jax.robot.commands.State`), ``p_ref_board_m (2,)``,
    ``h_ref_m`` (height reference above the board), ``wiped`` (bool: PEN_UP wiped the board this step)."""

    mode: np.ndarray
    p_ref_board_m: np.ndarray
    h_ref_m: np.ndarray
    wiped: np.ndarray


class Observation(NamedTuple):
    """What the controller reads from the simulator, the arm's 7 dofs only: ``qpos (7,)``, ``qvel (7,)``,
    ``qfrc_bias (7,)``, ``p_world_mount_m (3,)``, ``R_world_mount (3, 3)``, ``jacp_mount (3, 7)``,
    ``jacr_mount (3, 7)``: position, orientation and world-frame translational / rotational Jacobians of
    the ``pen_mount`` site (the nominal tip)."""

    qpos: np.ndarray
    qvel: np.ndarray
    qfrc_bias: np.ndarray
    p_world_mount_m: np.ndarray
    R_world_mount: np.ndarray
    jacp_mount: np.ndarray
    jacr_mount: np.ndarray


def make_constants(model: mujoco.MjModel, scene_cfg: scene.SceneConfig, cfg: ControlConfig,
                   q_nominal_rad: np.ndarray) -> ControllerConstants:
    """The constants for ``model`` built with ``scene_cfg`` (checks the workspace lies on the board and
    that the actuators are one torque motor per joint, in joint order)."""
    if model.nu != len(scene.JOINTS) or model.nv != model.nu + 1:
        raise ConfigError(f"the controller needs the 7 arm motors and the pen slide, got nv={model.nv}, "
                          f"nu={model.nu}; use humar_jax.robot.scene.load_model()")
    if not (np.all(model.actuator_trntype == mujoco.mjtTrn.mjTRN_JOINT)
            and np.array_equal(model.jnt_dofadr[model.actuator_trnid[:, 0]], np.arange(model.nu))
            and np.allclose(model.actuator_gear[:, 0], 1.0) and np.all(model.actuator_biastype == 0)):
        raise ConfigError("the controller needs torque motors (gear 1, no bias) on joints 1..7 in order; "
                          "use humar_jax.robot.scene.load_model()")
    half = np.asarray(scene_cfg.size_board_m) / 2
    x0, x1, y0, y1 = cfg.workspace_board_m
    if x0 < -half[0] or x1 > half[0] or y0 < -half[1] or y1 > half[1]:
        raise ConfigError(f"ControlConfig.workspace_board_m {cfg.workspace_board_m} exceeds the board "
                          f"(+-{half[0]:.3f}, +-{half[1]:.3f} m); shrink it or enlarge SceneConfig.size_board_m")
    q = np.asarray(q_nominal_rad, dtype=float)
    if q.shape != (model.nu,):
        raise ConfigError(f"q_nominal_rad must be ({model.nu},), got {q.shape}")
    gains = {f.name: float(getattr(cfg, f.name)) for f in dataclasses.fields(cfg)
             if f.name not in ("workspace_board_m", "q_seed_rad")}
    return ControllerConstants(
        R_world_board=scene.R_world_board(scene_cfg), p_world_board_m=np.asarray(scene_cfg.p_world_board_m, float),
        workspace_board_m=np.asarray(cfg.workspace_board_m, float), q_nominal_rad=q,
        ctrl_min=model.actuator_ctrlrange[:, 0].copy(), ctrl_max=model.actuator_ctrlrange[:, 1].copy(),
        transitions=cmds.transition_table(), state_direction=cmds.STATE_DIRECTION.copy(),
        state_pen_down=cmds.STATE_PEN_DOWN.copy(), dt_s=float(model.opt.timestep), **gains)


def initial_state(consts: ControllerConstants, obs: Observation) -> ControllerState:
    """INIT, the references at the tip's present position (no jump at the first step)."""
    p_b = consts.R_world_board.T @ (np.asarray(obs.p_world_mount_m) - consts.p_world_board_m)
    return ControllerState(mode=np.int32(cmds.State.INIT), p_ref_board_m=p_b[:2].copy(),
                           h_ref_m=np.float64(p_b[2]), wiped=np.bool_(False))


def controller_step(consts: ControllerConstants, state: ControllerState, command, obs: Observation, xp=np):
    """One control step (module docstring): ``(ctrl (nu,), next ControllerState)``.

    ``command``: an int :class:`~humar_jax.robot.commands.Command` code (scalar). ``xp``: ``numpy``
    or ``jax.numpy``. Pure: no MuJoCo call, no mutation.
    """
    c = consts
    mode = c.transitions[state.mode, command]
    down = c.state_pen_down[mode]
    dt = c.dt_s
    ws = c.workspace_board_m
    lo, hi = xp.stack([ws[0], ws[2]]), xp.stack([ws[1], ws[3]])
    p_ref = xp.clip(state.p_ref_board_m + c.speed_m_s * dt * c.state_direction[mode], lo, hi)
    v_ref = (p_ref - state.p_ref_board_m) / dt
    h_target = xp.where(down, -c.press_depth_m, c.hover_height_m)
    step = c.approach_speed_m_s * dt
    h_ref = state.h_ref_m + xp.clip(h_target - state.h_ref_m, -step, step)
    dh_ref = (h_ref - state.h_ref_m) / dt

    R = c.R_world_board
    p_b = R.T @ (obs.p_world_mount_m - c.p_world_board_m)
    v_b = R.T @ (obs.jacp_mount @ obs.qvel)
    f_xy = c.kp_plane_n_m * (p_ref - p_b[:2]) + c.kd_plane_n_s_m * (v_ref - v_b[:2])
    f_n = xp.clip(c.kp_normal_n_m * (h_ref - p_b[2]) + c.kd_normal_n_s_m * (dh_ref - v_b[2]),
                  -c.press_force_n, c.max_lift_force_n)
    f_world = R @ xp.concatenate([f_xy, f_n[None]])

    z_pen = obs.R_world_mount[:, 2]
    z_des = -R[:, 2]
    perp = xp.eye(3) - xp.outer(z_pen, z_pen)
    w = obs.jacr_mount @ obs.qvel
    moment = c.kp_tilt_nm_rad * xp.cross(z_pen, z_des) - c.kd_tilt_nm_s_rad * (perp @ w)
    tau_task = obs.jacp_mount.T @ f_world + obs.jacr_mount.T @ moment

    J = xp.concatenate([obs.jacp_mount, perp @ obs.jacr_mount], axis=0)
    nv = J.shape[1]
    A = J @ J.T + c.nullspace_damping * xp.eye(6)
    N = xp.eye(nv) - J.T @ xp.linalg.solve(A, J)
    tau_post = N @ (c.kp_posture_nm_rad * (c.q_nominal_rad - obs.qpos) - c.kd_posture_nm_s_rad * obs.qvel)
    ctrl = xp.clip(tau_task + tau_post + obs.qfrc_bias, c.ctrl_min, c.ctrl_max)
    new = ControllerState(mode=mode, p_ref_board_m=p_ref, h_ref_m=h_ref, wiped=command == cmds.Command.PEN_UP)
    return ctrl, new


def observe(model: mujoco.MjModel, data: mujoco.MjData, mount_site: int) -> Observation:
    """The :class:`Observation` of C MuJoCo ``data`` after ``mj_step1`` (or ``mj_forward``); the arm's
    dofs are the first ``nu`` (checked by :func:`make_constants`)."""
    n = model.nu
    jacp, jacr = np.zeros((3, model.nv)), np.zeros((3, model.nv))
    mujoco.mj_jacSite(model, data, jacp, jacr, mount_site)
    return Observation(qpos=data.qpos[:n].copy(), qvel=data.qvel[:n].copy(), qfrc_bias=data.qfrc_bias[:n].copy(),
                       p_world_mount_m=data.site_xpos[mount_site].copy(),
                       R_world_mount=data.site_xmat[mount_site].reshape(3, 3).copy(),
                       jacp_mount=jacp[:, :n].copy(), jacr_mount=jacr[:, :n].copy())


def solve_tip_ik(model: mujoco.MjModel, p_world_m: np.ndarray, z_world_tip: np.ndarray, q_seed_rad: np.ndarray,
                 iterations: int = 200, tol_m: float = 1e-6) -> np.ndarray:
    """Arm joints ``q_rad (7,)`` that put the ``pen_mount`` site (the tip with the pen fully out) at
    ``p_world_m (3,)`` with its axis along ``z_world_tip (3,)`` (damped least squares on
    ``mj_jacSite``, pulled towards ``q_seed_rad (7,)`` in the null space, kept in the joint ranges).
    Raises :class:`ConfigError` when the point is out of reach."""
    data = mujoco.MjData(model)
    sid = model.site(scene.MOUNT_SITE).id
    n = model.nu
    z_des = np.asarray(z_world_tip, float) / np.linalg.norm(z_world_tip)
    q = np.asarray(q_seed_rad, dtype=float).copy()
    if q.shape != (n,):
        raise ConfigError(f"q_seed_rad must hold the arm's {n} joint angles (rad), got shape {q.shape}")
    lo, hi = model.jnt_range[:n, 0], model.jnt_range[:n, 1]
    jacp, jacr = np.zeros((3, model.nv)), np.zeros((3, model.nv))
    err = np.inf
    for _ in range(iterations):
        data.qpos[:n] = q
        mujoco.mj_kinematics(model, data)
        mujoco.mj_comPos(model, data)
        z = data.site_xmat[sid].reshape(3, 3)[:, 2]
        e = np.r_[np.asarray(p_world_m) - data.site_xpos[sid], np.cross(z, z_des)]
        err = float(np.linalg.norm(e[:3]))
        if err < tol_m and np.linalg.norm(e[3:]) < 1e-6:
            break
        mujoco.mj_jacSite(model, data, jacp, jacr, sid)
        J = np.r_[jacp, jacr][:, :n]
        dq = J.T @ np.linalg.solve(J @ J.T + 1e-6 * np.eye(6), e)
        dq += 0.1 * (np.eye(n) - np.linalg.pinv(J) @ J) @ (np.asarray(q_seed_rad) - q)
        q = np.clip(q + dq, lo, hi)
    if err > 1e-4:
        raise ConfigError(f"the pen tip cannot reach {np.round(p_world_m, 4)} m (IK residual {err * 1e3:.1f} mm); "
                          "move the board or the workspace closer to the robot, or change ControlConfig.q_seed_rad")
    return q


@dataclasses.dataclass(frozen=True)
class SimResult:
    """A run of :func:`simulate`, one row per physics step ``T``: ``t_s (T,)``; ``p_world_tip_m (T, 3)``
    (the pen's tip site); ``p_board_tip_m (T, 3)`` (the same in board x, y and the height above the
    surface); ``h_mount_m (T,)`` (the controlled mount site's height); ``pen_in_m (T,)`` (how far the
    pen is pushed into its holder); ``in_contact (T,)`` (pen-tip / board contact in ``data.contact``);
    ``force_n (T,)`` (its normal force, ``mj_contactForce``); ``mode (T,)`` (the state after the step's
    command); ``wiped (T,)``; ``ctrl (T, 7)``; ``strokes``: the ink at the end
    (:func:`humar_jax.robot.ink.ink_strokes`), ``(n_i, 2)`` arrays in board coordinates (m)."""

    t_s: np.ndarray
    p_world_tip_m: np.ndarray
    p_board_tip_m: np.ndarray
    h_mount_m: np.ndarray
    pen_in_m: np.ndarray
    in_contact: np.ndarray
    force_n: np.ndarray
    mode: np.ndarray
    wiped: np.ndarray
    ctrl: np.ndarray
    strokes: list


def start_posture(model: mujoco.MjModel, scene_cfg: scene.SceneConfig, cfg: ControlConfig,
                  p_start_board_m=(0.0, 0.0)) -> np.ndarray:
    """``q_rad (7,)``: the tip ``hover_height_m`` above board point ``p_start_board_m (2,)``, pen on
    the board normal."""
    R = scene.R_world_board(scene_cfg)
    p_b = np.array([p_start_board_m[0], p_start_board_m[1], cfg.hover_height_m])
    return solve_tip_ik(model, np.asarray(scene_cfg.p_world_board_m) + R @ p_b, -R[:, 2], np.asarray(cfg.q_seed_rad))


def simulate(model: mujoco.MjModel, commands_per_step, scene_cfg: scene.SceneConfig | None = None,
             cfg: ControlConfig | None = None, p_start_board_m=(0.0, 0.0), q0_rad=None) -> SimResult:
    """Run the controller in C MuJoCo for ``len(commands_per_step)`` steps of ``model.opt.timestep``.

    ``commands_per_step (T,)``: int :class:`~humar_jax.robot.commands.Command` codes, one per step
    (:func:`humar_jax.robot.commands.scripted_commands`, or a label stream through a
    :class:`~humar_jax.robot.commands.CommandMap`, held over the steps of its frame). The arm starts
    at rest in ``q0_rad`` (default :func:`start_posture` above ``p_start_board_m``), which is also the
    posture term's ``q_nom``. ``model`` must be :func:`humar_jax.robot.scene.load_model` ``(scene_cfg)``.
    Each step: ``mj_step1`` (kinematics, contacts, bias forces), the control law, ``mj_step2``.
    """
    scene_cfg = scene.default_config() if scene_cfg is None else scene_cfg
    cfg = default_config() if cfg is None else cfg
    cmd = np.asarray(commands_per_step)
    if cmd.ndim != 1 or not np.issubdtype(cmd.dtype, np.integer) or cmd.size == 0:
        raise ConfigError(f"commands_per_step must be a non-empty (T,) int array of Command codes, got "
                          f"shape {cmd.shape} dtype {cmd.dtype}")
    if cmd.min() < 0 or cmd.max() >= len(cmds.Command):
        raise ConfigError(f"commands_per_step holds codes outside 0..{len(cmds.Command) - 1} (Command)")
    ids = scene.scene_ids(model)
    q0 = start_posture(model, scene_cfg, cfg, p_start_board_m) if q0_rad is None else np.asarray(q0_rad, float)
    consts = make_constants(model, scene_cfg, cfg, q0)
    data = mujoco.MjData(model)
    if q0.shape != (model.nu,):
        raise ConfigError(f"q0_rad must be the arm's ({model.nu},) joint angles, got {q0.shape}")
    data.qpos[:model.nu] = q0
    mujoco.mj_forward(model, data)
    state = initial_state(consts, observe(model, data, ids["mount_site"]))
    T = cmd.size
    p_tip, h_mount, pen_in = np.zeros((T, 3)), np.zeros(T), np.zeros(T)
    contact, force = np.zeros(T, bool), np.zeros(T)
    mode, wiped, ctrl = np.zeros(T, np.int32), np.zeros(T, bool), np.zeros((T, model.nu))
    t = np.zeros(T)
    for k in range(T):
        mujoco.mj_step1(model, data)
        obs = observe(model, data, ids["mount_site"])
        u, state = controller_step(consts, state, int(cmd[k]), obs)
        data.ctrl[:] = u
        t[k], mode[k], wiped[k], ctrl[k] = data.time, state.mode, state.wiped, u
        p_tip[k], pen_in[k] = data.site_xpos[ids["tip_site"]], data.qpos[ids["pen_qpos"]]
        h_mount[k] = consts.R_world_board[:, 2] @ (obs.p_world_mount_m - consts.p_world_board_m)
        mujoco.mj_step2(model, data)
        contact[k], force[k] = scene.pen_board_contact(model, data, ids)
    p_board = scene.board_from_world(p_tip, scene_cfg)
    return SimResult(t_s=t, p_world_tip_m=p_tip, p_board_tip_m=p_board, h_mount_m=h_mount, pen_in_m=pen_in,
                     in_contact=contact, force_n=force,
                     mode=mode, wiped=wiped, ctrl=ctrl, strokes=ink.ink_strokes(p_board, contact, wiped))
