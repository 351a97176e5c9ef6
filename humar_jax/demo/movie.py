"""``robot.gif``: the robot drawing what the recogniser decoded (one run, the paper's vote buffer
on the recognised labels), side by side with camera 1's view of the subject (the detector's 2D
keypoints and bones) and a caption (cue, true and recognised labels, the robot's command).

The arm is rendered offscreen by MuJoCo (:class:`mujoco.Renderer`); on a machine without a display
that needs ``MUJOCO_GL=egl`` (set here before MuJoCo is imported, unless already set) and Mesa's
EGL (docs/robot.md, "Rendering"). The run is :func:`humar_jax.robot.control.simulate` (C MuJoCo,
the same closed loop as the rollout); its torques are replayed step by step to get the posture at
each GIF frame, and the ink is drawn as capsules on the board (wiped by PEN_UP, as the robot does).
"""

from __future__ import annotations

import os

import numpy as np

from humar_jax.demo.config import RECOGNISER_RATE_HZ, Script

#: Size of each panel (pixels) and of the caption strip.
PANEL_WH = (320, 240)
CAPTION_H = 62
#: Ink: capsule radius and the spacing of the ink points drawn (m).
INK_RADIUS_M = 0.003
INK_STEP_M = 0.003
#: Extra bones drawn for the camera view: the trunk and the head (BONES holds the limbs and widths).
TRUNK = (("Neck", "Hip"), ("Head", "Neck"))


class RenderingUnavailable(Exception):
    """MuJoCo's offscreen rendering could not start (no OpenGL platform library, or MuJoCo was imported
    before ``MUJOCO_GL`` was set); the message says what to install or set."""


class _Offscreen:
    """MuJoCo's offscreen rendering with its own OpenGL context: EGL by default, or the backend that
    ``MUJOCO_GL`` names (``egl``, ``osmesa``, ``glfw``). It does not use :class:`mujoco.Renderer`,
    whose context type is fixed when MuJoCo is first imported (``humar``'s parser imports MuJoCo
    before this command runs); the calls are the ones it makes (``mjv_updateScene``, ``mjr_render``,
    ``mjr_readPixels``)."""

    def __init__(self, model, width: int, height: int, max_geom: int = 4000):
        import mujoco

        backend = os.environ.get("MUJOCO_GL", "egl").lower().strip() or "egl"
        self.model, self.ctx, self.con = model, None, None
        try:
            if backend == "osmesa":
                from mujoco.osmesa import GLContext
            elif backend in ("egl", "enable", "enabled", "on", "true", "1"):
                from mujoco.egl import GLContext
            else:
                from mujoco.glfw import GLContext
            self.ctx = GLContext(width, height)
            self.ctx.make_current()
            self.con = mujoco.MjrContext(model, mujoco.mjtFontScale.mjFONTSCALE_100)
            mujoco.mjr_setBuffer(mujoco.mjtFramebuffer.mjFB_OFFSCREEN, self.con)
        except Exception as exc:  # ImportError, EGL/OSMesa/GLFW or mujoco.FatalError: no context
            self.close()
            raise RenderingUnavailable(
                f"MuJoCo offscreen rendering failed ({type(exc).__name__}: {str(exc).strip()[:160]}) with "
                f"MUJOCO_GL={backend!r}; on a machine without a display use MUJOCO_GL=egl and install Mesa's EGL "
                "(Debian: libegl1 libgl1-mesa-dri), or MUJOCO_GL=osmesa with libosmesa6 (docs/robot.md, "
                "'Rendering')") from exc
        self.scene = mujoco.MjvScene(model, maxgeom=max_geom)
        self.option, self.perturb = mujoco.MjvOption(), mujoco.MjvPerturb()
        self.rect = mujoco.MjrRect(0, 0, width, height)
        self.rgb = np.zeros((height, width, 3), np.uint8)
        self.camera = mujoco.MjvCamera()
        self.camera.type = mujoco.mjtCamera.mjCAMERA_FREE
        self.camera.lookat[:] = (0.5, 0.0, 0.4)  # the whole arm and the board, from beside the robot's base
        self.camera.distance, self.camera.azimuth, self.camera.elevation = 1.25, 210.0, -30.0

    def update(self, data) -> None:
        import mujoco

        mujoco.mjv_updateScene(self.model, data, self.option, self.perturb, self.camera, mujoco.mjtCatBit.mjCAT_ALL,
                               self.scene)
        for flag in ("mjRND_SHADOW", "mjRND_REFLECTION", "mjRND_SKYBOX", "mjRND_HAZE"):  # 3x faster on Mesa
            self.scene.flags[getattr(mujoco.mjtRndFlag, flag)] = 0

    def render(self) -> np.ndarray:
        import mujoco

        self.ctx.make_current()
        mujoco.mjr_render(self.rect, self.scene, self.con)
        mujoco.mjr_readPixels(self.rgb, None, self.rect, self.con)
        return np.flipud(self.rgb).copy()

    def close(self) -> None:
        if self.con is not None:
            self.con.free()
            self.con = None
        if self.ctx is not None:
            self.ctx.free()
            self.ctx = None


def _frame_steps(n_steps: int, dt: float, fps: float) -> np.ndarray:
    return np.arange(0, n_steps, max(1, int(round(1.0 / (fps * dt)))))


def _ink_points(p_board, in_contact, wiped, k: int) -> list[np.ndarray]:
    """The board's ink after step ``k`` (strokes since the last wipe), thinned to :data:`INK_STEP_M`."""
    from humar_jax.robot import ink

    strokes = ink.ink_strokes(p_board[: k + 1], in_contact[: k + 1], wiped[: k + 1])
    out = []
    for s in strokes:
        keep = [0]
        for i in range(1, len(s)):
            if np.linalg.norm(s[i] - s[keep[-1]]) >= INK_STEP_M:
                keep.append(i)
        if keep[-1] != len(s) - 1:
            keep.append(len(s) - 1)
        out.append(s[keep])
    return out


def _add_ink(r, strokes, scene_cfg) -> None:
    import mujoco

    from humar_jax.robot import scene

    R = scene.R_world_board(scene_cfg)
    o = np.asarray(scene_cfg.p_world_board_m) + R[:, 2] * 0.0008
    sc = r.scene
    rgba = np.array([0.05, 0.15, 0.75, 1.0], np.float32)
    for s in strokes:
        pw = o + s[:, :1] * R[:, 0] + s[:, 1:2] * R[:, 1]
        if len(pw) == 1:
            pw = np.vstack([pw, pw + 1e-5 * R[:, 0]])
        for a, b in zip(pw[:-1], pw[1:]):
            if sc.ngeom >= sc.maxgeom:
                return
            g = sc.geoms[sc.ngeom]
            mujoco.mjv_initGeom(g, mujoco.mjtGeom.mjGEOM_CAPSULE, np.zeros(3), np.zeros(3), np.zeros(9), rgba)
            mujoco.mjv_connector(g, mujoco.mjtGeom.mjGEOM_CAPSULE, INK_RADIUS_M, a, b)
            sc.ngeom += 1


def _font(size: int = 12):
    from PIL import ImageFont

    try:
        return ImageFont.load_default(size=size)
    except TypeError:  # Pillow < 10.1: the fixed bitmap font
        return ImageFont.load_default()


def _camera_panel(trial, view: int, f: int, box, bones):
    from PIL import Image, ImageDraw

    img = Image.new("RGB", PANEL_WH, (245, 245, 245))
    d = ImageDraw.Draw(img)
    x0, y0, s = box

    def px(uv):
        return (uv[0] - x0) * s, (uv[1] - y0) * s

    gt, det, conf = trial["kp2d_gt_px"][f, view], trial["kp2d_px"][f, view], trial["kp2d_conf"][f, view]
    for a, b in bones:
        d.line([px(gt[a]), px(gt[b])], fill=(195, 195, 195), width=6)
    for a, b in bones:
        if np.all(np.isfinite(det[[a, b]])):
            low = min(conf[a], conf[b]) < 0.3
            d.line([px(det[a]), px(det[b])], fill=(230, 120, 30) if low else (20, 90, 200), width=2)
    for k in range(det.shape[0]):
        if np.all(np.isfinite(det[k])):
            x, y = px(det[k])
            d.ellipse([x - 2, y - 2, x + 2, y + 2], fill=(230, 120, 30) if conf[k] < 0.3 else (20, 60, 150))
    f12, f11 = _font(12), _font(11)
    d.text((5, 4), f"camera {view + 1}: the detector's 2D keypoints", fill=(30, 30, 30), font=f12)
    d.text((5, 19), "grey: true pose; orange: confidence < 0.3", fill=(110, 110, 110), font=f11)
    return img


def _crop_box(trial, view: int, frames: slice):
    """``(x0, y0, scale)`` mapping camera pixels into the panel: the pose range over ``frames`` (the
    session before the walk away, which may leave the panel) with a margin, the panel's aspect."""
    uv = trial["kp2d_gt_px"][frames, view].reshape(-1, 2)
    lo, hi = np.nanpercentile(uv, 0.5, axis=0), np.nanpercentile(uv, 99.5, axis=0)
    top = 34  # the panel's text
    c, half = 0.5 * (lo + hi), 0.5 * (hi - lo) * 1.05 + 6.0
    s = min(PANEL_WH[0] / (2 * half[0]), (PANEL_WH[1] - top) / (2 * half[1]))
    return c[0] - 0.5 * PANEL_WH[0] / s, c[1] - 0.5 * (PANEL_WH[1] - top) / s - top / s, s


def _caption(frame, t: float, f: int, f10: int, cue, labels: dict, commands, mode: str) -> None:
    """Cue, robot state, true and recognised labels in the strip below the panels."""
    from PIL import ImageDraw

    from humar_jax.robot import commands as C

    d = ImageDraw.Draw(frame)
    font = _font(12)
    last = [c for c in commands[: f10 + 1] if c != C.Command.NONE]
    lo, up = labels["lower"], labels["upper"]
    ln, un = lo["class_names"], up["class_names"]
    ok = lo["frame"][f] == lo["true"][f] and up["frame"][f] == up["true"][f]
    rec = (f"{ln[lo['frame'][f]] if lo['frame'][f] >= 0 else '-'} / "
           f"{un[up['frame'][f]] if up['frame'][f] >= 0 else '-'}")
    y = PANEL_WH[1] + 2
    d.text((6, y), f"t = {t:4.1f} s    cue: {cue.lower} / {cue.upper}", fill=(20, 20, 20), font=font)
    d.text((6, y + 15), f"true:        {ln[lo['true'][f]]} / {un[up['true'][f]]}", fill=(70, 70, 70), font=font)
    d.text((6, y + 30), f"recognised: {rec}", fill=(20, 120, 40) if ok else (200, 40, 30), font=font)
    d.text((6, y + 45), f"robot (paper's vote buffer): {mode}" +
           (f", last command {C.Command(int(last[-1])).name}" if last else ", no command yet"), fill=(20, 20, 120),
           font=font)


def write_gif(path, session, labels: dict, commands: np.ndarray, script: Script, setup, fps: float,
              on_frame=None) -> tuple[dict, object]:
    """Render the run of ``commands (F,)`` (10 Hz) and write ``path`` (atomically); returns
    ``({"frames", "fps", "wh", "seconds_per_frame", "run"}, the control.simulate result)``.
    ``on_frame(i, n)`` is called after each frame (progress). Raises :class:`RenderingUnavailable`."""
    import time

    import imageio.v2 as imageio
    import mujoco
    from PIL import Image

    from humar_jax.robot import commands as C
    from humar_jax.robot import control
    from humar_jax.safe_io import staged
    from humar_jax.skeletons import HALPE26, bones

    model = setup.model
    dt = float(model.opt.timestep)
    r = _Offscreen(model, *PANEL_WH)  # first: fail before the simulation when there is no OpenGL
    t0 = time.perf_counter()
    try:
        cfg = control.ControlConfig(speed_m_s=script.speed_m_s)
        sim = control.simulate(model, C.per_step(commands, RECOGNISER_RATE_HZ, dt), setup.scene_cfg, cfg,
                               p_start_board_m=script.start_board_m)
        data = mujoco.MjData(model)
        data.qpos[: model.nu] = control.start_posture(model, setup.scene_cfg, cfg, script.start_board_m)
        mujoco.mj_forward(model, data)
        names = list(HALPE26.names)
        bone_ix = [(a, b) for a, b, _ in bones(names)] + [(names.index(a), names.index(b)) for a, b in TRUNK]
        walk_away = int(np.searchsorted(session.time_s, session.cue_onsets_s()[-2]))
        box = _crop_box(session.trial, 0, slice(0, max(walk_away, 2)))
        t_cam, onsets = session.time_s, session.cue_onsets_s()
        n_steps = len(sim.t_s)
        frames_at = _frame_steps(n_steps, dt, fps)
        wh = (2 * PANEL_WH[0], PANEL_WH[1] + CAPTION_H)
        with staged(path) as (tmp,), imageio.get_writer(tmp, mode="I", duration=1000.0 / fps, loop=0) as gif:
            k = 0
            for i, ks in enumerate(frames_at):
                while k < ks:  # replay the simulated torques up to this frame's step (bit-identical physics)
                    mujoco.mj_step1(model, data)
                    data.ctrl[:] = sim.ctrl[k]
                    mujoco.mj_step2(model, data)
                    k += 1
                r.update(data)
                _add_ink(r, _ink_points(sim.p_board_tip_m, sim.in_contact, sim.wiped, max(ks - 1, 0)),
                         setup.scene_cfg)
                t = ks * dt
                f = max(0, min(int(np.searchsorted(t_cam, t + 1e-9, side="right")) - 1, len(t_cam) - 1))
                frame = Image.new("RGB", wh, (255, 255, 255))
                frame.paste(Image.fromarray(r.render()), (0, 0))
                frame.paste(_camera_panel(session.trial, 0, f, box, bone_ix), (PANEL_WH[0], 0))
                cue = script.cues[min(int(np.searchsorted(onsets, t, side="right")) - 1, len(script.cues) - 1)]
                _caption(frame, t, f, min(int(t * RECOGNISER_RATE_HZ + 1e-9), len(commands) - 1), cue, labels,
                         commands, C.State(int(sim.mode[min(ks, n_steps - 1)])).name)
                gif.append_data(np.asarray(frame))
                if on_frame is not None:
                    on_frame(i + 1, len(frames_at))
    finally:
        r.close()
    return {"frames": len(frames_at), "fps": float(fps), "wh": list(wh),
            "seconds_per_frame": (time.perf_counter() - t0) / max(len(frames_at), 1), "run": "recognised/vote"}, sim
