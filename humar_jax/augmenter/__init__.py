"""OpenCap v0.3 LSTM marker augmenter: spec (names, ranges), Flax net, weight import, training."""
