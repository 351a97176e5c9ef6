"""``humar demo``: the paper's experiment end to end, on a scripted synthetic session, in minutes.

1. **Scene** (:mod:`.session`): a subject of the paper's mean anthropometry performs the square
   protocol (:func:`humar_jax.robot.trials.square_protocol`: stand, sit down, then seated: left arm
   picking, come sign two arms, right arm picking, two arms picking, stop sign; then walk away),
   rendered by the HUMAR-S generator (:func:`humar_jax.synth.sessions.scripted_plan`): ground truth
   and the two cameras' noisy 2D keypoints (the paper's stereo rig).
2. **Perception** (:mod:`.perception`): the fused pipeline (triangulation, LSTM augmenter, IK
   calibrated on the standing start, the shipped recogniser at 10 Hz), each stage's error against
   the ground truth, the recogniser's accuracy per group.
3. **Robot** (:mod:`.drawing`): the labels -> commands by the paper's vote buffer and a CUSUM
   decoder -> the KUKA pen in C MuJoCo, for the recognised and for the true labels; latencies,
   spurious commands, square closure.
4. **Outputs** (:mod:`.figures`, :mod:`.movie`, :mod:`.report`): ``robot.gif``, ``timeline.png``,
   ``board.png``, ``stages.png``, ``report.md``, ``demo_metrics.json``, and the 3D keypoints,
   markers and angles (TRC, MOT).
"""

from humar_jax.demo.config import MAX_DURATION_S, MIN_DURATION_S, DemoConfig, default_config
from humar_jax.demo.run import run_demo

__all__ = ["MAX_DURATION_S", "MIN_DURATION_S", "DemoConfig", "default_config", "run_demo"]
