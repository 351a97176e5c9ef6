"""The live loop: cameras (or videos played as cameras) -> pose stage -> fused step -> UDP, in real time.

Threads: one **producer** per camera reads frames as they come (a video file is played at its own
frame rate, each frame stamped with the time it "arrives") into a one-frame mailbox: a newer frame
replaces an unread one, which is counted as dropped, so a slow consumer drops frames instead of
lagging behind. The **consumer** (the calling thread) takes each camera's newest frame as a frame
set (a camera whose newest frame is older than ``max_skew_s`` before the set's is left out and the
set flagged ``view_missing``; one that sent a frame stamped at or before its previous one has it
refused and counted ``out_of_order``), runs the pose stage on the views it has (or takes keypoints
from a keypoint source), the fused step (:mod:`humar_jax.pipeline.fused`), calibrates the subject
once its standing window is in (retrying every half window while it does not calibrate), sends the
frame's labels over UDP (:mod:`humar_jax.io.udp`) and keeps per-stage latency statistics. A frame
that fails (NaN, garbage, a person leaving) is flagged by the step and the loop carries on.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field

import numpy as np

from humar_jax.pipeline.state import FLAG_BITS

#: What the live statistics time per frame set (ms): waiting for the consumer, the pose stage, the
#: fused step, the UDP send, and capture to sent (end to end).
STAGES = ("queue", "pose", "step", "send", "end_to_end")


@dataclass
class Posted:
    """One camera frame: ``index`` (the source's own count), ``t_s`` (arrival, ``time.perf_counter``
    clock), ``image`` (H, W, 3) or ``keypoints`` (``(26, 2)`` px, ``(26,)`` confidence)."""

    index: int
    t_s: float
    image: np.ndarray | None = None
    keypoints: tuple[np.ndarray, np.ndarray] | None = None


class Mailbox:
    """A camera's newest frame, shared between its producer thread and the consumer."""

    def __init__(self, new_frame: threading.Condition):
        self._frame: Posted | None = None
        self._taken = True
        self._cv = new_frame
        self.produced = self.dropped = self.out_of_order = 0
        self.last_t = -np.inf
        self.finished = False

    def post(self, frame: Posted) -> None:
        with self._cv:
            if not frame.t_s > self.last_t:  # a stamp at or before the previous one: refused
                self.out_of_order += 1
                return
            self.last_t = frame.t_s
            self.produced += 1
            self.dropped += int(not self._taken)
            self._frame, self._taken = frame, False
            self._cv.notify_all()

    def finish(self) -> None:
        """The source has ended (or failed): wake the consumer so it stops waiting for it."""
        with self._cv:
            self.finished = True
            self._cv.notify_all()

    def take(self) -> Posted | None:
        """The newest frame if not taken yet (else None)."""
        if self._taken:
            return None
        self._taken = True
        return self._frame

    def peek_time(self) -> float | None:
        return None if self._taken or self._frame is None else self._frame.t_s


def capture_frames(source) -> Iterator[tuple[int, float | None, np.ndarray]]:
    """``(index, t, image)`` of an OpenCV source: a video file (``t`` = seconds from its start at its
    own frame rate: the producer plays it as a camera) or a camera index (``t`` None: stamped on
    arrival, as the device gives frames)."""
    import cv2

    is_camera = isinstance(source, int)
    cap = cv2.VideoCapture(source if is_camera else str(source))
    fps = cap.get(cv2.CAP_PROP_FPS)
    fps = fps if np.isfinite(fps) and fps > 0 else 30.0
    try:
        k = 0
        while True:
            ok, img = cap.read()
            if not ok:
                return
            yield k, None if is_camera else k / fps, img
            k += 1
    finally:
        cap.release()


class Producer(threading.Thread):
    """Feeds one mailbox from ``frames`` (an iterator of ``(index, t_rel_s | None, payload)``):
    a frame with a relative time is posted when the clock reaches it (a video played as a camera;
    ``t_rel_s`` may be made non-monotonic or delayed by a test to fake a faulty camera), one with
    ``None`` at once, stamped now. ``payload``: an image, or ``(uv (26, 2), conf (26,))``."""

    def __init__(self, mailbox: Mailbox, frames, t0_s: float, stop: threading.Event, name: str = "camera"):
        super().__init__(name=name, daemon=True)
        self.mailbox, self.frames, self.t0_s, self.stop = mailbox, frames, t0_s, stop
        self.error: BaseException | None = None

    def run(self) -> None:
        try:
            for index, t_rel, payload in self.frames:
                if self.stop.is_set():
                    break
                if t_rel is None:
                    t = time.perf_counter()
                else:
                    t = self.t0_s + float(t_rel)
                    delay = t - time.perf_counter()
                    if delay > 0 and self.stop.wait(delay):
                        break
                if isinstance(payload, tuple):
                    self.mailbox.post(Posted(index, t, keypoints=payload))
                else:
                    self.mailbox.post(Posted(index, t, image=payload))
        except BaseException as exc:  # noqa: BLE001 - reported by the consumer, never lost in a thread
            self.error = exc
        finally:
            self.mailbox.finish()


@dataclass
class LiveStats:
    """Counters and per-stage latency samples (ms) of a live run."""

    sets: int = 0
    flags: dict = field(default_factory=dict)
    samples: dict = field(default_factory=lambda: {s: [] for s in STAGES})
    calibrated_at: int | None = None
    calibration_tries: list = field(default_factory=list)

    def add(self, **ms) -> None:
        for k, v in ms.items():
            self.samples[k].append(float(v))

    def latency(self) -> dict:
        return {k: dict(p50=float(np.median(v)), p95=float(np.percentile(v, 95)), max=float(np.max(v)), n=len(v))
                for k, v in self.samples.items() if v}


class LiveLoop:
    """Runs the consumer side (see the module docstring) over ``mailboxes`` (one per view, in the
    rig's order). ``estimator(images) -> (xy (V, 26, 2), conf (V, 26))`` for image sources (None for
    keypoint sources); ``on_frame(set index, t_s, FrameOutput, flags)`` is called for each set
    (e.g. the UDP sender, a log); ``max_skew_s`` default: half a frame period."""

    def __init__(self, params, config, state, mailboxes: list[Mailbox], new_frame: threading.Condition,
                 estimator=None, on_frame: Callable | None = None, max_skew_s: float | None = None):
        self.params, self.config, self.state = params, config, state
        self.mailboxes, self.cv, self.estimator, self.on_frame = mailboxes, new_frame, estimator, on_frame
        self.max_skew_s = 0.5 / config.rate_hz if max_skew_s is None else float(max_skew_s)
        self.stats = LiveStats()
        self.last_t: float | None = None
        self._next_try = config.calibration_frames
        self._dropped_seen = 0
        self._calibration = None

    def _gather(self, timeout_s: float) -> list[Posted | None] | None:
        """The next frame set, or None when every source has finished (or nothing came in time)."""
        with self.cv:
            end = time.perf_counter() + timeout_s
            while all(m.peek_time() is None for m in self.mailboxes):
                if all(m.finished for m in self.mailboxes):
                    return None
                left = end - time.perf_counter()
                if left <= 0:
                    return []
                self.cv.wait(left)
            ref = max(t for m in self.mailboxes if (t := m.peek_time()) is not None)
            # give lagging cameras up to the skew to deliver this set's frame
            while True:
                late = [m for m in self.mailboxes if not m.finished and (m.peek_time() or -np.inf) < ref - self.max_skew_s]
                left = ref + self.max_skew_s - time.perf_counter()
                if not late or left <= 0:
                    break
                self.cv.wait(left)
            out = []
            for m in self.mailboxes:
                t = m.peek_time()
                out.append(m.take() if t is not None and t >= ref - self.max_skew_s else None)
            return out

    def _keypoints(self, frames: list[Posted | None]):
        V = len(frames)
        uv = np.full((V, 26, 2), np.nan, np.float32)
        conf = np.zeros((V, 26), np.float32)
        images = [f.image if f is not None and f.image is not None else None for f in frames]
        if self.estimator is not None and any(im is not None for im in images):
            have = [v for v, im in enumerate(images) if im is not None]
            xy, cf = self.estimator([images[v] for v in have], views=have)
            uv[have], conf[have] = xy, cf
        for v, f in enumerate(frames):
            if f is not None and f.keypoints is not None:
                uv[v], conf[v] = f.keypoints
        uv = np.where((conf > 0)[..., None], uv, np.nan).astype(np.float32)
        return uv, conf

    def process(self, frames: list[Posted | None]):
        """One frame set through the pose stage and the fused step -> (FrameOutput, flags) or
        None when the set is out of time order (dropped)."""
        from humar_jax.pipeline import fused as FU

        t_start = time.perf_counter()
        t_cap = max(f.t_s for f in frames if f is not None)
        if self.last_t is not None and not t_cap > self.last_t:
            return None
        dt = (t_cap - self.last_t) if self.last_t is not None else 1.0 / self.config.rate_hz
        self.last_t = t_cap
        uv, conf = self._keypoints(frames)
        t_pose = time.perf_counter()
        self.state, out = FU.step(self.params, self.state, uv, conf, np.float32(dt), config=self.config)
        flags = int(out.flags)  # blocks until the step is done
        t_step = time.perf_counter()
        if any(f is None for f in frames):
            flags |= FLAG_BITS["view_missing"]
        dropped = sum(m.dropped for m in self.mailboxes)
        if dropped > self._dropped_seen:
            flags |= FLAG_BITS["frame_dropped"]
            self._dropped_seen = dropped
        self._maybe_calibrate()
        if self.on_frame is not None:
            self.on_frame(self.stats.sets, t_cap, out, flags)
        t_sent = time.perf_counter()
        self.stats.add(queue=1e3 * (t_start - t_cap), pose=1e3 * (t_pose - t_start), step=1e3 * (t_step - t_pose),
                       send=1e3 * (t_sent - t_step), end_to_end=1e3 * (t_sent - t_cap))
        self.stats.sets += 1
        for bit, name in ((b, n) for n, b in FLAG_BITS.items()):
            if flags & bit:
                self.stats.flags[name] = self.stats.flags.get(name, 0) + 1
        return out, flags

    def _maybe_calibrate(self) -> None:
        """Once the standing window is in, calibrate on a snapshot of the state in a worker thread
        (the median window, the plausibility checks and the multi-start first pose take ~0.1-1 s:
        the loop keeps stepping meanwhile); when it is done, its body and IK start join the current
        state (a warm start from a frame a moment old, which the next frames' IK absorbs)."""
        import dataclasses

        from humar_jax.pipeline import fused as FU

        job = self._calibration
        if job is not None and not job.is_alive():
            self._calibration = None
            new, why = job.result
            self.stats.calibration_tries.append(why or "calibrated")
            if why:
                self._next_try = int(self.state.calib_count) + max(1, self.config.calibration_frames // 2)
            else:
                self.state = dataclasses.replace(self.state, body=new.body, x_ik=new.x_ik, calibrated=new.calibrated)
                self.stats.calibrated_at = self.stats.sets
            return
        if job is not None or bool(self.state.calibrated) or int(self.state.calib_count) < self._next_try:
            return
        snapshot = self.state

        class Job(threading.Thread):
            def run(inner):
                inner.result = FU.calibrate(self.params, snapshot, self.config)

        self._calibration = Job(name="calibration", daemon=True)
        self._calibration.start()

    def run(self, stop: threading.Event, duration_s: float | None = None, on_tick: Callable | None = None) -> LiveStats:
        """Process frame sets until every source ends, ``stop`` is set or ``duration_s`` passed."""
        t_end = None if duration_s is None else time.perf_counter() + duration_s
        while not stop.is_set() and (t_end is None or time.perf_counter() < t_end):
            frames = self._gather(timeout_s=0.5)
            if frames is None:
                break
            if frames:
                self.process(frames)
            if on_tick is not None:
                on_tick(self)
        return self.stats

    def counters(self) -> dict:
        return dict(frame_sets=self.stats.sets, produced=[m.produced for m in self.mailboxes],
                    dropped=[m.dropped for m in self.mailboxes], out_of_order=[m.out_of_order for m in self.mailboxes])


def warm_up(params, config, state, views: int) -> float:
    """Compile (or load from the persistent cache) everything a live run calls before the cameras
    start: the step, the calibration (its eager float64 operations compile on first use, ~2 s) and
    the first-pose solve, on the template body's own standing markers -> seconds it took."""
    import jax
    import jax.numpy as jnp

    from humar_jax.body.calibration import calibrate_static
    from humar_jax.body.fk import forward_kinematics
    from humar_jax.body.model import MARKER_NAMES
    from humar_jax.ik import solve as IK
    from humar_jax.pipeline import fused as FU

    t0 = time.perf_counter()
    uv = np.full((views, 26, 2), np.nan, np.float32)
    _, out = FU.step(params, state, uv, np.zeros((views, 26), np.float32), np.float32(1.0 / config.rate_hz),
                     config=config)
    jax.block_until_ready(out.flags)
    zero = jnp.zeros(IK.NUM_UNKNOWNS, jnp.float32)
    standing = np.asarray(forward_kinematics(state.body, zero[:6], zero[6:]).markers_world_m)
    body = calibrate_static(np.repeat(standing[None], 2, 0), MARKER_NAMES, float(state.height_m), float(state.mass_kg))
    jax.block_until_ready(IK.initial_pose_jit(body, jnp.asarray(standing), params.ik_weights, config.ik).x)
    return time.perf_counter() - t0
