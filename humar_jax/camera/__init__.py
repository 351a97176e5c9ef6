"""Camera model (projection, undistortion, default rig), calibration file I/O, checkerboard calibration."""
