"""The 22-DoF ISB body model: segments, frames, markers, forward kinematics, subject calibration."""
