"""humar-jax: biomechanically consistent, real-time human action recognition in JAX.

Conventions used everywhere in the package:

* World frame: right-handed, **Z up**, metres. Angles are radians inside the library and degrees
  only at the edges (files written for OpenSim, CLI printouts).
* Cameras: OpenCV pinhole model, extrinsics map world -> camera (``p_cam = R_cam_world @ p_world +
  t_cam_world``), pixels with the origin at the top-left pixel centre.
* Array names carry their frame and unit where it matters: ``p_world_m``, ``kp_px``, ``q_rad``.
* Shapes are written in docstrings as ``(frames, views, K, 2)``.
"""

__version__ = "0.1.0"
