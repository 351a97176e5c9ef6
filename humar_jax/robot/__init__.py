"""The robot side of the human-robot-interaction experiment: a simulated KUKA LBR iiwa 14 holding a
pen draws on a whiteboard, driven by the recogniser's action labels (docs/robot.md).

* :mod:`~humar_jax.robot.scene`: the packaged MJCF (primitive geometry, Menagerie's kinematics),
  Menagerie's own model for the check, the scene geometry config and the board frame.
* :mod:`~humar_jax.robot.commands`: commands, states, the label -> command mapping (data).
* :mod:`~humar_jax.robot.control`: the force-bounded drawing controller and a C MuJoCo loop.
* :mod:`~humar_jax.robot.ink`: contact flags -> strokes on the board.
* :mod:`~humar_jax.robot.decoders`: labels' probabilities -> confirmed labels (the paper's vote
  buffer, a CUSUM decoder), pure and jittable.
* :mod:`~humar_jax.robot.trials`: simulated label streams (the square protocol with recognition
  errors at measured confusion rates), decoding to commands, latency / spurious metrics.
* :mod:`~humar_jax.robot.rollouts`: batched physics of those trials, C MuJoCo or MJX, and the
  square's closure metrics.
* :mod:`~humar_jax.robot.server`: the robot process (``humar robot``): UDP datagrams -> decoder ->
  commands -> the simulation, paced by the wall clock; survives garbage and a silent sender.
"""
