"""The pipeline above the stages: derived inputs of a dataset (triangulation -> augmenter -> IK), later the fused per-frame step."""
