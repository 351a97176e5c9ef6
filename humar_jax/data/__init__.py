"""Datasets and file formats: TRC, OpenPose JSON, OpenSim .mot, CSV, and the HUMAR-S generator."""
