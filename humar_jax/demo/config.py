"""The demo's settings (:class:`DemoConfig`) and the scripted session they define: the paper's
square protocol (:func:`humar_jax.robot.trials.square_protocol`) with cue durations fitted to the
session length, and the robot's speed and start so that the square fits the board's workspace."""

from __future__ import annotations

from dataclasses import dataclass

from humar_jax.errors import ConfigError

#: Longest demo session, seconds (the demo is one scripted session; datasets belong to `humar synth`).
MAX_DURATION_S = 600.0
#: Shortest: 12 s still holds every cue of the square (about 1.4 s each), too short for the
#: recogniser's 2 s window to follow; the default gives it 4 s per side.
MIN_DURATION_S = 12.0
#: Cue durations of the default 32 s session (s): standing rest (the subject is calibrated on its
#: first 1.5 s), sitting down (PEN_DOWN), each of the four sides, stop sign (PAUSE), walking (PEN_UP:
#: long enough for standing up, ~2 s, and a recognised walk).
BASE_CUES_S = {"rest": 3.0, "pen_down": 4.0, "side": 4.0, "stop": 3.0, "pen_up": 6.0}
#: The shortest standing rest: the calibration window (1.5 s) must fit before the subject sits.
MIN_REST_S = 2.0
#: The recogniser's rate (the shipped checkpoint's, Hz): the camera rate must be a multiple of it.
RECOGNISER_RATE_HZ = 10.0
#: Pen speed (the controller's default, m/s) and the largest square side that fits the workspace
#: (x +-0.15 m, y +-0.12 m on the board) with room for a late command.
PEN_SPEED_M_S = 0.05
MAX_SIDE_M = 0.20


@dataclass(frozen=True)
class DemoConfig:
    """Settings of the demo.

    Attributes:
        duration_s: length of the scripted session (the cues are scaled to it; rounded to 0.1 s).
        rate_hz: camera frame rate, a multiple of the recogniser's 10 Hz, 10-60 Hz.
        seed: random seed of the scene (subject style, reaction delays, motion, detector noise).
        install_weights: fetch the OpenCap augmenter weights through pip when they are missing.
        calibration_s: length of the standing window the subject is calibrated on.
        fps: frame rate of ``robot.gif`` (each frame is one MuJoCo render, ~70 ms on 2 CPU cores).
        progress: show a progress bar on stderr.
    """

    duration_s: float = 32.0
    rate_hz: float = 30.0
    seed: int = 0
    install_weights: bool = True
    calibration_s: float = 1.5
    fps: float = 10.0
    progress: bool = True

    def validate(self) -> None:
        from humar_jax.validate import check_range, check_rate_hz, check_seed

        check_range("--duration-s", self.duration_s, MIN_DURATION_S, MAX_DURATION_S,
                    f"{MIN_DURATION_S:g} s holds one square")
        rate = check_rate_hz("--rate-hz", self.rate_hz, 10.0, 60.0)
        if abs(rate / RECOGNISER_RATE_HZ - round(rate / RECOGNISER_RATE_HZ)) > 1e-9:
            raise ConfigError(f"--rate-hz must be a multiple of the recogniser's {RECOGNISER_RATE_HZ:g} Hz "
                              f"(10, 20, 30, 40, 50 or 60), got {self.rate_hz!r}")
        check_range("--calibration-s", self.calibration_s, 0.5, MIN_REST_S - 0.2)
        check_range("--fps", self.fps, 1.0, 30.0, "one MuJoCo render per GIF frame")
        check_seed("--seed", self.seed)


def default_config() -> DemoConfig:
    return DemoConfig()


@dataclass(frozen=True)
class Script:
    """The session the demo scripts: ``cues`` (:class:`humar_jax.robot.trials.Cue`, in order),
    ``side_s`` (the time a side is asked for), ``speed_m_s`` and ``side_m`` (the pen's speed and the
    square's side that a recogniser without delay jitter would draw), ``start_board_m`` (where the
    pen starts: the square's first corner, so that the square is centred on the board)."""

    cues: tuple
    side_s: float
    speed_m_s: float
    side_m: float
    start_board_m: tuple[float, float]

    @property
    def duration_s(self) -> float:
        return float(sum(c.duration_s for c in self.cues))


def script(config: DemoConfig) -> Script:
    """The square protocol fitted to ``config.duration_s`` (module docstring): the rest keeps at least
    :data:`MIN_REST_S`, the other cues share the remaining time in :data:`BASE_CUES_S`'s proportions,
    every cue a whole number of 0.1 s recogniser frames (the walking cue takes the rounding)."""
    from humar_jax.robot.trials import square_protocol

    b = BASE_CUES_S
    total = sum(b.values()) + 3 * b["side"]
    D = round(float(config.duration_s), 1)
    rest = max(MIN_REST_S, round(b["rest"] * D / total, 1))
    k = (D - rest) / (total - b["rest"])
    pen_down, side, stop = (max(0.5, round(b[n] * k, 1)) for n in ("pen_down", "side", "stop"))
    pen_up = round(D - rest - pen_down - 4 * side - stop, 1)
    if pen_up < 0.5:
        raise ConfigError(f"--duration-s {config.duration_s:g} leaves no time to walk away; use >= {MIN_DURATION_S:g}")
    cues = square_protocol(side_s=side, rest_s=rest, pen_down_s=pen_down, stop_s=stop, pen_up_s=pen_up)
    speed = min(PEN_SPEED_M_S, MAX_SIDE_M / side)
    side_m = speed * side
    return Script(cues, side, speed, side_m, (-0.5 * side_m, -0.5 * side_m))
