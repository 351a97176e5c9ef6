"""File formats: TRC, OpenSim .mot, OpenPose JSON, CSV keypoints."""
