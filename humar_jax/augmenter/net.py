"""LSTM marker augmenter (OpenCap v0.3) in JAX: keypoints -> 43 anatomical ``_study`` markers.

The network is OpenCap's (Falisse et al.), as shipped with Pose2Sim: two independent parts,

* **lower**: 15 keypoints (Neck, shoulders, hips, knees, ankles, heels, toes) -> 4 stacked
  LSTM(128) -> dense 105 = 35 markers (pelvis, legs, feet, trunk, hip joint centres);
* **upper**: 7 keypoints (Neck, shoulders, elbows, wrists) -> 5 stacked LSTM(128) -> dense 24 =
  8 markers (elbow and wrist epicondyles / styloids).

Per frame and part, the input vector is ``[(kp - mid_hip) / height (3F values), height_m,
mass_kg]``, z-scored with the part's ``mean``/``std``; the output is ``marker = y * height +
mid_hip``, with ``mid_hip = (RHip + LHip) / 2``. These statistics live in OpenSim's Y-up frame;
:func:`humar_jax.conventions.yup_from_world` / ``world_from_yup`` turn the Z-up world into it and
back.

Running it (streaming state, input-rate adaptation, sequences, windows) is
:mod:`humar_jax.augmenter.stream`, whose public names are re-exported here: :func:`init_state`,
:func:`step`, :func:`step_flagged`, :func:`augment_sequence`, :func:`augment_windowed`.

Weights are installed once with ``humar augmenter install`` (:mod:`humar_jax.augmenter.weights`)
and loaded with :func:`load_augmenter`.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import partial
from pathlib import Path

import flax.linen as nn
import jax
import jax.numpy as jnp
import numpy as np

from humar_jax.errors import HumarError
from humar_jax.validate import check_rate_hz
from humar_jax.skeletons import HALPE26, gather_named

from humar_jax.augmenter.spec import (  # noqa: F401  (re-exported: the net's public names)
    AUGMENTED_MARKERS,
    HIDDEN,
    LOWER_FEATURES,
    LOWER_LAYERS,
    LOWER_RESPONSES,
    MODEL_VERSION,
    PART_SPECS,
    UPPER_FEATURES,
    UPPER_LAYERS,
    UPPER_RESPONSES,
    TRAINING_RATE_HZ,
)
from humar_jax.augmenter.stream import (  # noqa: F401  (re-exported: running the net)
    AugmenterRateError,
    AugmenterRateWarning,
    StreamState,
    augment_sequence,
    augment_windowed,
    init_state,
    plan_rate,
    plan_substeps,
    step,
    step_flagged,
)
from humar_jax.augmenter.weights import read_installed

_RHIP = HALPE26.index("RHip")
_LHIP = HALPE26.index("LHip")


# ----------------------------------------------------------------------------------------------
# Flax network
# ----------------------------------------------------------------------------------------------


def _keras_bias_init(key, shape, dtype=jnp.float32):
    """Keras' LSTM bias init (``unit_forget_bias``): zeros, forget gate 1."""
    h = shape[0] // 4
    return jnp.zeros(shape, dtype).at[h : 2 * h].set(1.0)


class KerasLSTMCell(nn.Module):
    """One LSTM layer with Keras' gate order and activations, so OpenCap's weights load as they are.

    ``z = [x, h] @ kernel + bias`` with ``kernel (F + H, 4H)`` = Keras' ``kernel (F, 4H)`` stacked
    on its ``recurrent_kernel (H, 4H)`` (one matrix-vector product per layer instead of two: 1.6x
    faster per frame on CPU), ``bias (4H,)``, gates in Keras order ``i, f, c, o``; sigmoid gates
    and tanh cell activation (Keras 2 defaults, checked against the ONNX graph).
    """

    hidden: int = HIDDEN

    @nn.compact
    def __call__(self, carry: tuple[jax.Array, jax.Array], x: jax.Array):
        h, c = carry
        n_in = x.shape[-1]

        def init(key, shape, dtype=jnp.float32):
            k1, k2 = jax.random.split(key)
            w_x = nn.initializers.glorot_uniform()(k1, (n_in, shape[1]), dtype)
            w_h = nn.initializers.orthogonal()(k2, (self.hidden, shape[1]), dtype)
            return jnp.concatenate([w_x, w_h], axis=0)

        kernel = self.param("kernel", init, (n_in + self.hidden, 4 * self.hidden))
        bias = self.param("bias", _keras_bias_init, (4 * self.hidden,))
        z = jnp.concatenate([x, h], axis=-1) @ kernel + bias
        i, f, g, o = jnp.split(z, 4, axis=-1)
        c_new = jax.nn.sigmoid(f) * c + jax.nn.sigmoid(i) * jnp.tanh(g)
        h_new = jax.nn.sigmoid(o) * jnp.tanh(c_new)
        return (h_new, c_new), h_new


class AugmenterLSTM(nn.Module):
    """``num_layers`` stacked :class:`KerasLSTMCell` then a linear dense layer, one frame at a time."""

    num_layers: int
    num_outputs: int
    hidden: int = HIDDEN

    @nn.compact
    def __call__(self, carry: tuple, x: jax.Array):
        """``carry``: per layer ``(h, c)`` each ``(..., H)``; ``x (..., F)`` -> ``(carry, y (..., num_outputs))``."""
        new = []
        for i in range(self.num_layers):
            layer_carry, x = KerasLSTMCell(self.hidden, name=f"lstm_{i}")(carry[i], x)
            new.append(layer_carry)
        return tuple(new), nn.Dense(self.num_outputs, name="dense")(x)


# ----------------------------------------------------------------------------------------------
# Pytrees
# ----------------------------------------------------------------------------------------------


@partial(jax.tree_util.register_dataclass)
@dataclass(frozen=True)
class AugmenterPart:
    """One network (lower or upper body) with its input statistics.

    Attributes:
        params: Flax parameters of :class:`AugmenterLSTM` (``{"lstm_0": ..., "dense": ...}``).
        mean, std: ``(3F + 2,)`` z-score statistics of the input vector.
        name: ``"lower"``, ``"upper"`` or a user's name (static).
        feature_names: the F input keypoints (HALPE26 names, static).
        response_names: the R output markers (static).
        num_layers, hidden: architecture (static).
    """

    params: dict
    mean: jax.Array
    std: jax.Array
    name: str = field(metadata=dict(static=True))
    feature_names: tuple[str, ...] = field(metadata=dict(static=True))
    response_names: tuple[str, ...] = field(metadata=dict(static=True))
    num_layers: int = field(metadata=dict(static=True))
    hidden: int = field(default=HIDDEN, metadata=dict(static=True))

    @property
    def net(self) -> AugmenterLSTM:
        return AugmenterLSTM(self.num_layers, 3 * len(self.response_names), self.hidden)


@partial(jax.tree_util.register_dataclass, data_fields=["parts"], meta_fields=["training_rate_hz"],
         drop_fields=["source"])
@dataclass(frozen=True)
class Augmenter:
    """The augmenter: its parts, run side by side; outputs concatenated in part order.

    ``training_rate_hz`` is the frame rate the networks were trained at (one LSTM step stands for
    ``1 / training_rate_hz`` s): :data:`~humar_jax.augmenter.spec.TRAINING_RATE_HZ` (60 Hz) for
    OpenCap's installed models, the TRCs' ``DataRate`` for a model of
    :func:`humar_jax.augmenter.train.train` (its checkpoint records it). ``init_state`` /
    ``augment_*`` plan the input-rate adaptation against it. It is static pytree metadata, so it
    survives ``jax.tree.map`` and jit; the kernels never read it (the plan is in the
    :class:`StreamState`), and only models trained at different rates compile separately.

    ``source`` (where the weights came from) is for people only: it is not part of the pytree
    (``drop_fields``), so two copies of the same weights in different folders share every
    compiled kernel; inside a jitted function, and after ``jax.tree.map``, it reads ``""``.
    """

    parts: tuple[AugmenterPart, ...]
    training_rate_hz: float = TRAINING_RATE_HZ
    source: str = field(default="", compare=False)

    def __post_init__(self):
        object.__setattr__(self, "training_rate_hz", check_rate_hz("the augmenter's training rate",
                                                                    self.training_rate_hz))

    @property
    def marker_names(self) -> tuple[str, ...]:
        return tuple(n for p in self.parts for n in p.response_names)


def load_augmenter(weights_dir: str | Path | None = None) -> Augmenter:
    """Load the installed OpenCap v0.3 augmenter (lower + upper).

    Args:
        weights_dir: folder holding ``v0.3_lower/`` and ``v0.3_upper/`` as written by
            ``humar augmenter install``; default ``humar_jax.paths.cache_dir() / "augmenter"``.
    Raises:
        MissingWeightsError: naming ``humar augmenter install`` when they are not there.
    """
    root, arrays = read_installed(weights_dir)
    parts = tuple(
        AugmenterPart(
            params={k: {kk: jnp.asarray(vv) for kk, vv in v.items()} for k, v in params.items()},
            mean=jnp.asarray(mean, jnp.float32),
            std=jnp.asarray(std, jnp.float32),
            name=part,
            feature_names=PART_SPECS[part][0],
            response_names=PART_SPECS[part][1],
            num_layers=PART_SPECS[part][2],
        )
        for part, (params, mean, std) in arrays.items()
    )
    return Augmenter(parts=parts, training_rate_hz=TRAINING_RATE_HZ, source=str(root))


# ----------------------------------------------------------------------------------------------
# Public helpers (running the network: humar_jax.augmenter.stream)
# ----------------------------------------------------------------------------------------------


#: Plausible ratio of the median mid-hip -> Neck distance to the subject's height (about 0.3 for
#: adults); outside it the keypoints are not in metres (a TRC whose ``Units`` header is wrong) or the
#: height is wrong.
TRUNK_RATIO_RANGE = (0.1, 0.6)


def check_keypoint_scale(kp_world_m: np.ndarray, height_m: float, source: str = "the keypoints") -> None:
    """Refuse keypoints whose size does not fit the subject's height (NumPy, whole sequences).

    ``kp_world_m (T, 26, 3)`` HALPE26. The median over frames of ``|Neck - mid-hip|`` divided by
    ``height_m`` must lie in :data:`TRUNK_RATIO_RANGE`; a TRC in millimetres labelled ``m`` (or the
    reverse) is off by 1000 and gets a :class:`HumarError` saying so. Frames lacking either point
    are ignored; a sequence with none is not checked.
    """
    kp = np.asarray(kp_world_m, dtype=float)
    mid = 0.5 * (kp[:, _RHIP] + kp[:, _LHIP])
    trunk = np.linalg.norm(kp[:, HALPE26.index("Neck")] - mid, axis=-1)
    trunk = trunk[np.isfinite(trunk)]
    if trunk.size == 0:
        return
    ratio = float(np.median(trunk)) / float(height_m)
    lo, hi = TRUNK_RATIO_RANGE
    if not lo <= ratio <= hi:
        hint = ""
        for unit, f in (("millimetres", 1e-3), ("centimetres", 1e-2), ("metres", 1e3)):
            if lo <= ratio * f <= hi:
                hint = f" The file's numbers look like {unit}: fix the TRC's Units header (line 3) or convert it."
        raise HumarError(
            f"{source}: the mid-hip to Neck distance is {np.median(trunk):.4g} m for a subject "
            f"{height_m:g} m tall (ratio {ratio:.3g}, expected {lo:g}-{hi:g}), so the keypoints are not "
            f"in metres or the height is wrong.{hint}"
        )


def neck_fill(names: tuple[str, ...] | list[str], p_world_m: np.ndarray) -> tuple[list[str], np.ndarray]:
    """Pose2Sim's convention for a keypoint set without ``Neck``: the mid-shoulder point (NumPy).

    ``p_world_m (T, K, 3)`` -> names and positions with ``Neck`` appended when it was missing.
    """
    names = list(names)
    if "Neck" in names or not {"RShoulder", "LShoulder"} <= set(names):
        return names, p_world_m
    neck = 0.5 * (p_world_m[:, names.index("RShoulder")] + p_world_m[:, names.index("LShoulder")])
    return names + ["Neck"], np.concatenate([p_world_m, neck[:, None]], axis=1)


def halpe26_from_named(names: tuple[str, ...] | list[str], p_world_m: np.ndarray, parts: tuple[AugmenterPart, ...]) -> np.ndarray:
    """Named keypoints ``(T, K, 3)`` (any Pose2Sim/OpenCap set) -> ``(T, 26, 3)`` HALPE26, NaN where absent.

    Raises a :class:`HumarError` naming the keypoints the augmenter needs and the file lacks.
    """
    names, p_world_m = neck_fill(names, np.asarray(p_world_m, dtype=float))
    need = {"RHip", "LHip"} | {n for p in parts for n in p.feature_names}
    missing = sorted(need - set(names))
    if missing:
        raise HumarError(
            f"the marker augmenter needs keypoints {', '.join(missing)}, which the input lacks "
            "(it takes Pose2Sim / OpenCap names: BODY_25(B), HALPE_26 and similar sets with feet)"
        )
    return gather_named(p_world_m, names, HALPE26.names)
