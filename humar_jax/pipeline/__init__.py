"""The pipeline above the stages: derived inputs of a dataset (triangulation -> augmenter -> IK), the fused per-frame step (:mod:`~humar_jax.pipeline.fused`) and its drivers."""
