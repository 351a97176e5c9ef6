"""AcT-mu and AcT-mu-SAR: a small Transformer encoder that labels joint-angle windows.

Input: a window of ``N`` frames of ``F`` joint angles, ``x (B, N, F)``; output: class logits, one
per window (``"act"``) or one per frame (the other variants). The four variants are the rows of
the paper's ablation (Table III):

============  ==========================================  =========  ==========  =====
variant       paper row                                   labels     mask        T-MSE
============  ==========================================  =========  ==========  =====
``act``       AcT-mu (baseline, Mazzia et al.)            last frame none (CLS)  no
``act-loss``  AcT-mu (modified loss)                      per frame  none        yes
``act-mask``  AcT-mu (causal mask)                        per frame  causal      no
``sar``       AcT-mu-SAR (modified loss + causal mask)    per frame  causal      yes
============  ==========================================  =========  ==========  =====

Architecture (the paper's "Transformer" section, with Mazzia et al.'s code, github.com/PIC4SeR/AcT
``utils/transformer.py`` and ``utils/trainer.py``, where the paper is silent):

* each frame is projected to ``d_model`` by one Dense layer (paper eq. 1, AcT ``build_act``);
* ``"act"`` prepends a learned class token (AcT ``PatchClassEmbedding``: he-normal init); a learned
  positional embedding of ``N`` (``N + 1`` with the token) rows is *added* (AcT: a Keras
  ``Embedding``, uniform(-0.05, 0.05) init). No dropout on the embedding (AcT has none);
* ``num_layers`` **post-LN** encoder layers, as the paper writes them and as AcT codes them:
  ``z = LayerNorm(x + Dropout(MHA(x)))``, ``x' = LayerNorm(z + Dropout(FFN(z)))``, with
  ``FFN = Dense(mlp_dim), GELU, Dense(d_model)``. Dropout placement is AcT's (its ``dropout1`` on
  the attention output and ``dropout2`` on the FFN output, before each residual sum; no dropout on
  the attention weights or inside the FFN); LayerNorm epsilon 1e-6 and the exact (erf) GELU are
  AcT's (Keras ``LayerNormalization(epsilon=1e-6)``, ``tf.nn.gelu``). Dense kernels are
  Glorot-uniform with zero biases (Keras' defaults, which AcT keeps);
* the causal variants mask attention with the lower-triangular boolean matrix of the paper's
  "Temporal causal mask" section (position ``i`` sees ``j <= i``). The paper says the 0/1 matrix
  is *added* to the logits, which would not mask anything; we apply it as a mask (logits of
  ``j > i`` set to the most negative float before the softmax), which is what the text means;
* an MLP head ``Dense(head_dim), GELU, Dense(num_classes)`` on the class token (``"act"``) or on
  every frame. AcT's code has **no activation** between its two head layers (a linear
  ``Dense(256)`` then ``Dense(classes)``), and the paper's eq. names a single ``W_MLP (C, d)``;
  ``head_activation="none"`` gives AcT's head, the default ``"gelu"`` is this project's choice
  (the brief's). The parameter count is the same either way.

AcT-mu's hyper-parameters in AcT's ``utils/config.yaml`` (``micro``): 1 head, 4 layers,
``d_model = 64 * heads = 64``, feed-forward ``d_ff = 4 * d_model = 256`` (``trainer.py``; the
config's ``MLP: 256`` is the *head* width), **dropout 0.3**; its training uses label smoothing 0.1
and AdamW with weight decay 1e-4 (not part of this module).

Parameter count, 20k or 200k? For the defaults (``d = 64``, ``mlp_dim = head_dim = 256``, 4
layers, window 20) each encoder layer holds ``4 (d^2 + d) = 16,640`` attention weights (Q, K, V
and output projections with biases), ``2 d mlp + mlp + d = 33,088`` feed-forward weights and
``4 d = 256`` LayerNorm scales and offsets: 49,984 per layer, **199,936** for the four. The head
adds ``d head + head = 16,640`` plus ``head C + C``, the input projection ``F d + d``, the
positional embedding ``N d`` (and ``d`` more plus the class token's ``d`` for ``"act"``). Totals
(:func:`count_params`, checked in the tests):

* 12 inputs, 7 classes: 220,487 (per-step variants), 220,615 (``"act"``);
* 22 inputs, 17 classes: 223,697 (per-step), 223,825 (``"act"``);
* AcT-mu as AcT's code builds it for MPOSE2021 (13 keypoints x 4 channels = 52 inputs, 30 frames,
  20 classes, class token): 227,156.

So the paper's "approximately 20k parameters" (for both AcT-mu and its own model) is wrong by a
factor of ten: the encoder alone has 200k, the whole network 220k-227k, about 200k as the issue
says. Even a single-linear head (the paper's ``W_MLP``) leaves about 204k. The count is
dominated by ``L (4 d^2 + 2 d mlp)``, independent of the input and class counts.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from functools import partial

import flax.linen as nn
import jax
import jax.numpy as jnp
import numpy as np

from humar_jax.errors import ConfigError

#: The ablation rows of the paper's Table III (see the module docstring).
VARIANTS = ("act", "act-loss", "act-mask", "sar")
#: Activations allowed between the two head layers ("none" = AcT's code).
HEAD_ACTIVATIONS = ("gelu", "none")

_LN_EPS = 1e-6  # Keras LayerNormalization(epsilon=1e-6), as in AcT
_dense_init = nn.initializers.xavier_uniform()  # Keras' glorot_uniform


def _pos_init(key, shape, dtype=jnp.float32):
    """Keras ``Embedding``'s default: uniform in [-0.05, 0.05)."""
    return jax.random.uniform(key, shape, dtype, -0.05, 0.05)


@dataclass(frozen=True, kw_only=True)
class ModelConfig:
    """Architecture and loss settings of the recogniser (hashable: a static jit argument).

    Attributes:
        variant: one of :data:`VARIANTS`.
        window: ``N``, frames per window (the positional embedding has this many rows).
        num_inputs: ``F``, features per frame (joint angles; 12 lower-limb or 18 upper-limb in
            the paper's experiments, 22 for the whole vector).
        num_classes: ``C``.
        d_model, num_heads, num_layers: encoder width, heads, depth (AcT-mu: 64, 1, 4).
        mlp_dim: encoder feed-forward width (AcT: ``4 * d_model``).
        head_dim: hidden width of the MLP head (AcT-mu: 256).
        head_activation: ``"gelu"`` or ``"none"`` (AcT's linear head) between the head layers.
        dropout: rate after attention and after the FFN (AcT-mu: 0.3).
        tmse_lambda: weight of the T-MSE term (paper: 0.15, as MS-TCN).
        tmse_tau: T-MSE truncation of ``|delta log p|`` (paper and MS-TCN: 4).
    """

    variant: str = "sar"
    window: int = 20
    num_inputs: int = 22
    num_classes: int = 17
    d_model: int = 64
    num_heads: int = 1
    num_layers: int = 4
    mlp_dim: int = 256
    head_dim: int = 256
    head_activation: str = "gelu"
    dropout: float = 0.3
    tmse_lambda: float = 0.15
    tmse_tau: float = 4.0

    def __post_init__(self):
        self.validate()

    @property
    def per_step(self) -> bool:
        """One label per frame (all variants but ``"act"``, which labels the window by a class token)."""
        return self.variant != "act"

    @property
    def causal(self) -> bool:
        """Lower-triangular attention mask."""
        return self.variant in ("act-mask", "sar")

    @property
    def uses_tmse(self) -> bool:
        """The loss adds ``tmse_lambda * T-MSE`` to the cross-entropy."""
        return self.variant in ("act-loss", "sar")

    @property
    def num_tokens(self) -> int:
        """Sequence length inside the encoder: ``window`` (+1 for the class token of ``"act"``)."""
        return self.window + (0 if self.per_step else 1)

    def replace(self, **changes) -> "ModelConfig":
        return dataclasses.replace(self, **changes)

    def validate(self) -> "ModelConfig":
        """Raise :class:`~humar_jax.errors.ConfigError` naming the bad setting; return ``self``."""
        if self.variant not in VARIANTS:
            raise ConfigError(f"model variant {self.variant!r} is not one of {', '.join(VARIANTS)}")
        if self.head_activation not in HEAD_ACTIVATIONS:
            raise ConfigError(f"head_activation {self.head_activation!r} is not one of "
                              f"{', '.join(HEAD_ACTIVATIONS)}")
        for name in ("window", "num_inputs", "num_classes", "d_model", "num_heads", "num_layers",
                     "mlp_dim", "head_dim"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 1:
                raise ConfigError(f"model setting {name} must be a positive integer, got {value!r}")
        if self.num_classes < 2:
            raise ConfigError(f"num_classes must be at least 2, got {self.num_classes}")
        if self.per_step and self.uses_tmse and self.window < 2:
            raise ConfigError(f"variant {self.variant!r} smooths consecutive frames (T-MSE): "
                              f"window must be at least 2 frames, got {self.window}")
        if self.d_model % self.num_heads:
            raise ConfigError(f"d_model ({self.d_model}) must be divisible by num_heads ({self.num_heads})")
        if not 0.0 <= float(self.dropout) < 1.0:
            raise ConfigError(f"dropout must be in [0, 1), got {self.dropout}")
        if not np.isfinite(self.tmse_lambda) or self.tmse_lambda < 0:
            raise ConfigError(f"tmse_lambda must be a finite number >= 0, got {self.tmse_lambda}")
        if not np.isfinite(self.tmse_tau) or self.tmse_tau <= 0:
            raise ConfigError(f"tmse_tau (a bound on |delta log p|) must be > 0, got {self.tmse_tau}")
        return self


def causal_mask(n: int) -> np.ndarray:
    """``(1, 1, n, n)`` boolean, ``True`` where query ``i`` may attend key ``j`` (``j <= i``).

    A NumPy constant, so it is static under jit (broadcast over batch and heads).
    """
    return np.tril(np.ones((n, n), dtype=bool))[None, None]


class EncoderLayer(nn.Module):
    """One post-LN Transformer encoder layer (paper eqs. 2-3; AcT's ``TransformerEncoderLayer``)."""

    d_model: int
    num_heads: int
    mlp_dim: int
    dropout: float

    @nn.compact
    def __call__(self, x: jax.Array, mask: np.ndarray | None, train: bool) -> jax.Array:
        """``x (B, T, d_model)``, ``mask (1, 1, T, T)`` bool or None -> ``(B, T, d_model)``."""
        y = nn.MultiHeadDotProductAttention(
            num_heads=self.num_heads, qkv_features=self.d_model, out_features=self.d_model,
            dropout_rate=0.0, kernel_init=_dense_init, name="attention",
        )(x, x, mask=mask, deterministic=True)
        y = nn.Dropout(self.dropout)(y, deterministic=not train)
        z = nn.LayerNorm(epsilon=_LN_EPS, name="norm_attention")(x + y)
        f = nn.Dense(self.mlp_dim, kernel_init=_dense_init, name="ffn_in")(z)
        f = nn.Dense(self.d_model, kernel_init=_dense_init, name="ffn_out")(nn.gelu(f, approximate=False))
        f = nn.Dropout(self.dropout)(f, deterministic=not train)
        return nn.LayerNorm(epsilon=_LN_EPS, name="norm_ffn")(z + f)


class ActionTransformer(nn.Module):
    """The recogniser: ``x (B, N, F)`` -> logits ``(B, C)`` (``"act"``) or ``(B, N, C)`` (per-step)."""

    config: ModelConfig

    @nn.compact
    def __call__(self, x: jax.Array, train: bool) -> jax.Array:
        # full float32 products on every backend (humar_jax.precision): with a GPU's TF32 default the
        # streaming step's probabilities moved by 6e-4 from the offline path's (measured on an H200)
        with jax.default_matmul_precision("highest"):
            cfg = self.config
            if x.ndim != 3 or x.shape[1:] != (cfg.window, cfg.num_inputs):
                raise ValueError(f"ActionTransformer expects x (batch, {cfg.window}, {cfg.num_inputs}) "
                                 f"(window, num_inputs of its config), got {x.shape}")
            h = nn.Dense(cfg.d_model, kernel_init=_dense_init, name="embed")(x.astype(jnp.float32))
            if not cfg.per_step:
                cls = self.param("cls_token", nn.initializers.he_normal(), (1, 1, cfg.d_model))
                h = jnp.concatenate([jnp.broadcast_to(cls, (h.shape[0], 1, cfg.d_model)), h], axis=1)
            h = h + self.param("pos_embedding", _pos_init, (cfg.num_tokens, cfg.d_model))
            mask = causal_mask(cfg.num_tokens) if cfg.causal else None
            for i in range(cfg.num_layers):
                h = EncoderLayer(cfg.d_model, cfg.num_heads, cfg.mlp_dim, cfg.dropout,
                                 name=f"encoder_{i}")(h, mask, train)
            if not cfg.per_step:
                h = h[:, 0]
            h = nn.Dense(cfg.head_dim, kernel_init=_dense_init, name="head_hidden")(h)
            if cfg.head_activation == "gelu":
                h = nn.gelu(h, approximate=False)
            return nn.Dense(cfg.num_classes, kernel_init=_dense_init, name="head_out")(h)


def init_params(config: ModelConfig, rng: jax.Array) -> dict:
    """Fresh parameters (the ``"params"`` collection, what an optimiser updates)."""
    x = jnp.zeros((1, config.window, config.num_inputs), jnp.float32)
    return ActionTransformer(config).init(rng, x, train=False)["params"]


def count_params(params) -> int:
    """Number of scalars in a parameter pytree."""
    return int(sum(np.size(leaf) for leaf in jax.tree.leaves(params)))


def window_logits(params: dict, config: ModelConfig, x: jax.Array) -> jax.Array:
    """The online label's logits at each window's last frame, deterministic: ``(B, N, F) -> (B, C)``.

    ``"act"``: the class-token output; per-step variants: the last frame's output (with a causal
    mask it depends on no frame after it, so it equals a streaming step).
    """
    logits = ActionTransformer(config).apply({"params": params}, x, train=False)
    return logits if not config.per_step else logits[:, -1]


@partial(jax.jit, static_argnames="config")
def predict_last(params: dict, config: ModelConfig, x: jax.Array) -> jax.Array:
    """Class probabilities at the window's last frame, ``x (B, N, F) -> (B, C)`` (jitted, no dropout)."""
    return jax.nn.softmax(window_logits(params, config, x), axis=-1)
