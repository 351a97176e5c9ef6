"""The drawing scene: a KUKA LBR iiwa 14 with a pen on its flange, a whiteboard, a floor, a light.

Two models load here, both as C MuJoCo ``mujoco.MjModel``:

* :func:`load_model` -- the package's own model, ``assets/iiwa14_pen.xml``: primitive geometry
  (capsules, cylinders, boxes; no meshes, so it needs no data file) with Menagerie's kinematics and
  inertias copied from its MJCF text (Menagerie ``kuka_iiwa_14``, BSD-3-Clause, derived from Drake's
  URDF; see the XML's header). The board pose and size and the pen's length come from a
  :class:`SceneConfig` (applied through ``mujoco.MjSpec`` before compiling).
* :func:`load_menagerie_model` -- Menagerie's own ``scene.xml`` from the shared data, the
  independent reference ``tests/test_robot_scene.py`` compares the forward kinematics against.

Frames (used throughout ``humar_jax.robot``):

* ``world``: MuJoCo's world, z up, the robot base at the origin.
* ``board``: origin at the centre of the writing surface; ``z`` is the surface's outward normal
  (towards the pen); ``x`` is "right" and ``y`` is "forward" for the commands
  (:mod:`humar_jax.robot.commands`). By default the board lies horizontally in front of the robot,
  so, seen from the robot looking along +x_world, right = -y_world and forward = +x_world (away
  from the base). ``R_world_board`` maps board coordinates to world ones.
* ``tip``: the ``pen_tip`` site, at the pen's far end on its axis; its z axis is the pen axis
  pointing out of the flange. ``mount``: the ``pen_mount`` site, rigid on the flange, where the tip
  is when the pen is fully out; the controller positions it (the pen slides, see below).

The pen sits in a spring-loaded holder (a slide joint ``pen_slide`` along the pen axis, ``q`` = how
far the pen is pushed in, ``0..pen_travel_m``; spring ``pen_spring_n_m`` with ``pen_preload_n`` at
``q = 0``, viscous damping ``pen_damping_n_s_m``), as pen plotters and drawing robots hold a pen. It
is there for a reason found in simulation: with the pen rigid on the flange, the tip's friction on
the board (through the arm's inertia coupling of lateral and normal motion) made it hop at ~50 Hz
while sliding (in contact 40 % of the steps, 10 N peaks), whatever the controller's normal damping
or MuJoCo's contact parameters; the light sprung pen stays on the board, provided the friction
cones are elliptic (``option cone="elliptic"``): with pyramidal ones it still bounced (in contact
98 % of the steps, ink broken into ~90 strokes over a square).

Only the pen-tip sphere (geom ``pen_tip``) and the board (geom ``board``) collide; the arm's
geometry is visual (no self- or floor-collision is modelled). Actuators are joint torque motors
(Menagerie's torque limits as ``ctrlrange``): the controller (:mod:`humar_jax.robot.control`)
computes torques, so the force the pen presses with is set directly and bounded by clipping,
rather than emerging from a position servo's stiffness. Joint damping (2 N m s/rad) and armature
(0.01 kg m^2) are added (not in Menagerie; the real arm's gears have both): the damping is
integrated implicitly by ``implicitfast`` and keeps the light wrist stable at a 2 ms step.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import mujoco
import numpy as np

from humar_jax.errors import ConfigError, InputFileError
from humar_jax.paths import shared_data_dir

#: The packaged MJCF (primitive geometry, no meshes).
MODEL_XML = Path(__file__).resolve().parent / "assets" / "iiwa14_pen.xml"
#: Menagerie's folder name inside the shared data.
MENAGERIE_DIR = "kuka_iiwa_14"
#: The arm's bodies, base to flange, named as in Menagerie.
LINK_BODIES: tuple[str, ...] = ("base", "link1", "link2", "link3", "link4", "link5", "link6", "link7", "attachment")
JOINTS: tuple[str, ...] = tuple(f"joint{i}" for i in range(1, 8))
FLANGE_SITE = "attachment_site"
TIP_SITE = "pen_tip"
MOUNT_SITE = "pen_mount"
PEN_JOINT = "pen_slide"
TIP_GEOM = "pen_tip"
BOARD_GEOM = "board"
BOARD_BODY = "board"


@dataclasses.dataclass(frozen=True)
class SceneConfig:
    """Scene geometry (metres; quaternions ``(w, x, y, z)``, MuJoCo's order).

    ``p_world_board_m``: centre of the writing surface; ``quat_world_board``: the board frame's
    orientation (module docstring; the default turns board x to -y_world, board y to +x_world, so
    the board lies flat, normal up); ``size_board_m``: full extent along board x and y;
    ``thickness_board_m``: the box's thickness (behind the surface). ``pen_length_m``: flange to
    tip (pen fully out); ``pen_radius_m``: the barrel; ``tip_radius_m``: the colliding sphere at the
    tip (the tip site is its far pole). ``friction``: sliding friction coefficient of pen tip and
    board. ``pen_travel_m``, ``pen_spring_n_m``, ``pen_preload_n``, ``pen_damping_n_s_m``: the
    spring-loaded holder (module docstring); pushed in by ``q`` the pen presses with
    ``pen_preload_n + pen_spring_n_m * q`` at rest.
    """

    p_world_board_m: tuple[float, float, float] = (0.55, 0.0, 0.2)
    quat_world_board: tuple[float, float, float, float] = (0.7071067811865476, 0.0, 0.0, -0.7071067811865476)
    size_board_m: tuple[float, float] = (0.6, 0.5)
    thickness_board_m: float = 0.02
    pen_length_m: float = 0.12
    pen_radius_m: float = 0.008
    tip_radius_m: float = 0.004
    friction: float = 0.3
    pen_travel_m: float = 0.012
    pen_spring_n_m: float = 400.0
    pen_preload_n: float = 1.0
    pen_damping_n_s_m: float = 4.0

    def __post_init__(self):
        if len(self.p_world_board_m) != 3 or len(self.quat_world_board) != 4 or len(self.size_board_m) != 2:
            raise ConfigError("SceneConfig: p_world_board_m needs 3 numbers, quat_world_board 4 (w, x, y, z), "
                              "size_board_m 2 (metres)")
        if not np.all(np.isfinite(self.p_world_board_m)):
            raise ConfigError(f"SceneConfig.p_world_board_m must be finite metres, got {self.p_world_board_m}")
        if abs(np.linalg.norm(self.quat_world_board) - 1.0) > 1e-6:
            norm = np.linalg.norm(self.quat_world_board)
            raise ConfigError(f"SceneConfig.quat_world_board must be a unit quaternion (w, x, y, z), got "
                              f"{self.quat_world_board} (norm {norm:.6f}); normalise it")
        for name in ("thickness_board_m", "pen_length_m", "pen_radius_m", "tip_radius_m", "friction",
                     "pen_travel_m", "pen_spring_n_m", "pen_preload_n", "pen_damping_n_s_m"):
            if not getattr(self, name) > 0:
                raise ConfigError(f"SceneConfig.{name} must be > 0, got {getattr(self, name)}")
        if min(self.size_board_m) <= 0 or max(self.size_board_m) > 3.0:
            raise ConfigError(f"SceneConfig.size_board_m must be in metres, in (0, 3], got {self.size_board_m}")
        if not 0.03 <= self.pen_length_m <= 0.4:
            raise ConfigError(f"SceneConfig.pen_length_m must be in metres, 0.03..0.4, got {self.pen_length_m}")
        if not self.tip_radius_m <= self.pen_radius_m < self.pen_length_m / 3:
            raise ConfigError("SceneConfig: need tip_radius_m <= pen_radius_m < pen_length_m / 3, got "
                              f"{self.tip_radius_m}, {self.pen_radius_m}, {self.pen_length_m}")


def default_config() -> SceneConfig:
    return SceneConfig()


def R_world_board(cfg: SceneConfig) -> np.ndarray:
    """``(3, 3)`` rotation of the board frame (columns: board x, y, z in world coordinates)."""
    R = np.zeros(9)
    mujoco.mju_quat2Mat(R, np.asarray(cfg.quat_world_board, dtype=float))
    return R.reshape(3, 3)


def board_from_world(p_world_m: np.ndarray, cfg: SceneConfig) -> np.ndarray:
    """Points ``(..., 3)`` in world coordinates -> board coordinates ``(..., 3)``: ``[..., :2]`` on the
    surface plane, ``[..., 2]`` the height above it (metres)."""
    p = np.asarray(p_world_m, dtype=float)
    if p.shape[-1] != 3:
        raise ConfigError(f"board_from_world expects points (..., 3) in metres, got shape {p.shape}")
    return (p - np.asarray(cfg.p_world_board_m)) @ R_world_board(cfg)


def _like(current, value: float):
    """``value`` in the shape the MjSpec attribute ``current`` has (a scalar, or a vector whose first
    entry is the linear coefficient, the rest zero)."""
    if np.ndim(current) == 0:
        return float(value)
    out = np.zeros(np.shape(current))
    out[0] = value
    return out


def _spec(cfg: SceneConfig) -> mujoco.MjSpec:
    if not MODEL_XML.is_file():
        raise InputFileError(f"the packaged robot model {MODEL_XML} is missing; reinstall humar-jax "
                             "(pip install -e .) so humar_jax/robot/assets/ is present")
    spec = mujoco.MjSpec.from_file(str(MODEL_XML))
    board = spec.body(BOARD_BODY)
    board.pos = np.asarray(cfg.p_world_board_m, dtype=float)
    board.quat = np.asarray(cfg.quat_world_board, dtype=float)
    g = spec.geom(BOARD_GEOM)
    g.size = np.array([cfg.size_board_m[0] / 2, cfg.size_board_m[1] / 2, cfg.thickness_board_m / 2])
    g.pos = np.array([0.0, 0.0, -cfg.thickness_board_m / 2])
    L, r, rt = cfg.pen_length_m, cfg.pen_radius_m, cfg.tip_radius_m
    barrel = spec.geom("pen_barrel")
    barrel.size = np.array([r, 0.0, 0.0])
    barrel.fromto = np.array([0.0, 0.0, r, 0.0, 0.0, L - 2 * rt - r])
    tip = spec.geom(TIP_GEOM)
    tip.size = np.array([rt, 0.0, 0.0])
    tip.pos = np.array([0.0, 0.0, L - rt])
    spec.site(TIP_SITE).pos = np.array([0.0, 0.0, L])
    spec.site(MOUNT_SITE).pos = np.array([0.0, 0.0, L])
    slide = spec.joint(PEN_JOINT)
    slide.range = np.array([0.0, cfg.pen_travel_m])
    # MuJoCo 4 keeps stiffness and damping as 3-vectors (linear term first); earlier, as scalars
    slide.stiffness = _like(slide.stiffness, cfg.pen_spring_n_m)
    slide.springref = -cfg.pen_preload_n / cfg.pen_spring_n_m
    slide.damping = _like(slide.damping, cfg.pen_damping_n_s_m)
    for name in (BOARD_GEOM, TIP_GEOM):
        spec.geom(name).friction = np.array([cfg.friction, 0.005, 0.0001])
    pen = spec.body("pen")
    pen.ipos = np.array([0.0, 0.0, L / 2])
    return spec


def load_model(cfg: SceneConfig | None = None) -> mujoco.MjModel:
    """The packaged iiwa 14 + pen + board model, with the board and pen of ``cfg`` (default
    :func:`default_config`). Needs no data file."""
    cfg = default_config() if cfg is None else cfg
    return _spec(cfg).compile()


def menagerie_scene_path(root: Path | None = None) -> Path:
    """``<shared data>/kuka_iiwa_14/scene.xml`` (or under ``root``)."""
    return Path(root if root is not None else shared_data_dir()) / MENAGERIE_DIR / "scene.xml"


def load_menagerie_model(path: Path | None = None) -> mujoco.MjModel:
    """Menagerie's iiwa 14 scene (meshes and all) from the shared data, the kinematic reference."""
    path = Path(path) if path is not None else menagerie_scene_path()
    if not path.is_file():
        raise InputFileError(f"Menagerie's iiwa 14 scene not found at {path}; put MuJoCo Menagerie's "
                             f"kuka_iiwa_14 folder in the shared data (or set HUMAR_SHARED_DATA)")
    try:
        return mujoco.MjModel.from_xml_path(str(path))
    except ValueError as exc:
        raise InputFileError(f"cannot load the MJCF {path}: {exc}") from exc


def scene_ids(model: mujoco.MjModel) -> dict[str, int]:
    """Ids of what the controller and the ink need: ``tip_site``, ``mount_site``, ``flange_site``,
    ``tip_geom``, ``board_geom``, ``board_body``, ``pen_qpos`` (the slide's qpos address). Raises
    :class:`ConfigError` for a model without them."""
    try:
        return {
            "tip_site": model.site(TIP_SITE).id, "mount_site": model.site(MOUNT_SITE).id,
            "flange_site": model.site(FLANGE_SITE).id, "pen_qpos": int(model.jnt_qposadr[model.joint(PEN_JOINT).id]),
            "tip_geom": model.geom(TIP_GEOM).id, "board_geom": model.geom(BOARD_GEOM).id,
            "board_body": model.body(BOARD_BODY).id,
        }
    except KeyError as exc:
        raise ConfigError(f"the model lacks {exc}; use humar_jax.robot.scene.load_model()") from exc


def pen_board_contact(model: mujoco.MjModel, data: mujoco.MjData, ids: dict[str, int]) -> tuple[bool, float]:
    """Whether the pen-tip geom touches the board in ``data.contact`` (a contact of that geom pair
    with distance <= 0), and the total normal force of those contacts (N, from ``mj_contactForce``;
    valid after ``mj_step``/``mj_forward``, for the state the contacts were detected in)."""
    pair = {ids["tip_geom"], ids["board_geom"]}
    touching, force = False, 0.0
    f6 = np.zeros(6)
    for i in range(data.ncon):
        c = data.contact[i]
        if {int(c.geom[0]), int(c.geom[1])} == pair and c.dist <= 0.0:
            touching = True
            mujoco.mj_contactForce(model, data, i, f6)
            force += float(f6[0])
    return touching, force
