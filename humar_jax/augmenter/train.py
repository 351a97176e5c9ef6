"""Train your own marker augmenter: the OpenCap architecture fitted with optax on keypoint->marker pairs.

A lab with its own marker set records keypoints (e.g. triangulated from video) together with its
markers (e.g. from motion capture), as two TRCs per trial (or one TRC holding both, as OpenCap's
``*_PostAugmentation`` files do). :func:`pairs_from_trc` reads them; :func:`train` fits one
:class:`~humar_jax.augmenter.net.AugmenterPart` (stacked LSTMs + dense, Keras layout) with the same
input/output normalisation as OpenCap's models: inputs ``[(kp - mid_hip)/height, height, mass]``
z-scored with statistics of the training split, outputs ``(marker - mid_hip)/height``; the loss is
the mean squared error of those outputs (NaN targets masked). Training draws random windows of
``config.window`` frames from the training split; validation runs each validation segment whole,
from a zero state, exactly as streaming inference does. The best validation checkpoint is kept
(flax serialization + a JSON description) and can be used wherever the installed model is:
``load_trained(path)`` returns an :class:`~humar_jax.augmenter.net.Augmenter`.

**Rate.** A model learns the time scale of its training data: one LSTM step per training frame.
:func:`pairs_from_trc` keeps the TRCs' ``DataRate`` (refusing files whose rates differ),
:func:`save_checkpoint` writes it as ``training_rate_hz`` and :func:`load_trained` gives it to the
:class:`~humar_jax.augmenter.net.Augmenter`, whose input-rate adaptation (``plan_rate``) then aims
at that rate. A checkpoint without the key (written before it existed) loads as
:data:`~humar_jax.augmenter.spec.TRAINING_RATE_HZ` (60 Hz), what those versions assumed.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from functools import partial
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np
import optax
from flax import serialization

from humar_jax.augmenter import net as A
from humar_jax.augmenter import stream as S
from humar_jax.chunks import scan_chunks
from humar_jax.conventions import yup_from_world
from humar_jax import interrupts
from humar_jax.safe_io import staged
from humar_jax.validate import check_count, check_range, check_rate_hz, check_subject
from humar_jax.io.trc import read_trc_world
from humar_jax.errors import ConfigError, InputFileError
from humar_jax.skeletons import HALPE26
from humar_jax.precision import full_f32


#: Accepted ranges of the integer hyper-parameters (a typo must not ask for days or all the memory).
TRAIN_LIMITS = {"num_layers": (1, 16), "hidden": (1, 4096), "window": (2, 1000), "batch_size": (1, 4096),
                "epochs": (1, 10_000), "steps_per_epoch": (1, 100_000)}


@dataclass(frozen=True)
class TrainConfig:
    """Training hyper-parameters. ``num_layers``/``hidden`` default to OpenCap's lower model."""

    num_layers: int = A.LOWER_LAYERS
    hidden: int = A.HIDDEN
    window: int = 30
    batch_size: int = 32
    epochs: int = 20
    steps_per_epoch: int = 50
    learning_rate: float = 1e-3
    val_fraction: float = 0.2
    seed: int = 0

    def __post_init__(self):
        for name, (lo, hi) in TRAIN_LIMITS.items():
            check_count(f"training {name}", getattr(self, name), lo, hi)
        check_range("the learning rate", self.learning_rate, 1e-9, 1.0)
        if not 0.0 <= self.val_fraction < 1.0:
            raise ConfigError(f"val_fraction must be in [0, 1), got {self.val_fraction}")


def default_config() -> TrainConfig:
    return TrainConfig()


@dataclass(frozen=True)
class Pairs:
    """Training pairs: per trial, keypoints ``(T_i, 26, 3)`` and markers ``(T_i, R, 3)``, world
    metres, all sampled at ``rate_hz`` (the trained model's ``training_rate_hz``)."""

    keypoints_world_m: tuple[np.ndarray, ...]
    markers_world_m: tuple[np.ndarray, ...]
    height_m: tuple[float, ...]
    mass_kg: tuple[float, ...]
    marker_names: tuple[str, ...]
    rate_hz: float = A.TRAINING_RATE_HZ


def pairs_from_arrays(keypoints_world_m, markers_world_m, height_m, mass_kg, marker_names,
                      rate_hz: float = A.TRAINING_RATE_HZ) -> Pairs:
    """Build :class:`Pairs` from lists of arrays (one entry per trial, all at ``rate_hz``: give the
    data's real frame rate), checking shapes."""
    kps = tuple(np.asarray(k, dtype=float) for k in keypoints_world_m)
    mks = tuple(np.asarray(m, dtype=float) for m in markers_world_m)
    if len(kps) != len(mks) or not kps:
        raise ConfigError(f"need as many keypoint as marker trials (got {len(kps)} and {len(mks)})")
    hs = tuple(float(h) for h in np.broadcast_to(np.asarray(height_m, float), (len(kps),)))
    ms = tuple(float(m) for m in np.broadcast_to(np.asarray(mass_kg, float), (len(kps),)))
    for h, m in zip(hs, ms):
        check_subject(h, m)
    for i, (k, m) in enumerate(zip(kps, mks)):
        if k.ndim != 3 or k.shape[1:] != (HALPE26.size, 3):
            raise ValueError(f"keypoints must be (T, 26, 3) HALPE26, got {k.shape}")
        A.check_keypoint_scale(k, hs[i], source=f"training trial {i + 1}")
        if m.shape != (k.shape[0], len(marker_names), 3):
            raise ConfigError(f"markers {m.shape} do not match keypoints {k.shape} and {len(marker_names)} names")
    return Pairs(kps, mks, hs, ms, tuple(marker_names), check_rate_hz("the training data's frame rate", rate_hz))


def pairs_from_trc(keypoint_trcs, marker_trcs, height_m, mass_kg, marker_names=None, up: str | None = None) -> Pairs:
    """Read trials of (keypoint TRC, marker TRC); both may be the same file.

    ``marker_names`` defaults to every marker of the first marker TRC that is not a keypoint name.
    Frames are paired by index; both files of a trial must have the same number of frames, and
    every file the same ``DataRate`` (kept in :attr:`Pairs.rate_hz`; resample first otherwise).
    """
    kps, mks, rates = [], [], {}
    names = None if marker_names is None else tuple(marker_names)
    for kp_path, mk_path in zip(keypoint_trcs, marker_trcs, strict=True):
        ktrc, kp, _ = read_trc_world(kp_path, up, verify_up=True)
        mtrc, mk, _ = read_trc_world(mk_path, up, verify_up=True)
        if names is None:
            names = tuple(n for n in mtrc.names if n not in set(HALPE26.names) | {"midHip", "CHip"})
        missing = [n for n in names if n not in mtrc.names]
        if missing:
            raise InputFileError(f"{mk_path} lacks markers {', '.join(missing)}")
        if ktrc.num_frames != mtrc.num_frames:
            raise InputFileError(f"{kp_path} has {ktrc.num_frames} frames but {mk_path} has {mtrc.num_frames}")
        for path, trc in ((kp_path, ktrc), (mk_path, mtrc)):
            rates.setdefault(float(trc.rate_hz), str(path))
        if len(rates) > 1:
            (r0, p0), (r1, p1) = list(rates.items())[:2]
            raise InputFileError(f"the training TRCs have different DataRates: {p0} is {r0:g} Hz but {p1} is {r1:g} Hz; "
                                 "a model learns one time scale, so resample them to one rate first")
        kps.append(A.halpe26_from_named(ktrc.names, kp, ()))
        mks.append(mk[:, [mtrc.names.index(n) for n in names]])
    if not names:
        raise InputFileError("the marker TRC holds no markers besides the keypoints: nothing to learn")
    n = len(kps)
    hs = np.broadcast_to(np.asarray(height_m, float), (n,)) if np.ndim(height_m) == 0 or len(height_m) == 1 else height_m
    ms = np.broadcast_to(np.asarray(mass_kg, float), (n,)) if np.ndim(mass_kg) == 0 or len(mass_kg) == 1 else mass_kg
    return pairs_from_arrays(kps, mks, np.ravel(hs), np.ravel(ms), names, rate_hz=next(iter(rates)))


# ----------------------------------------------------------------------------------------------


def _raw_io(pairs: Pairs, feature_names: tuple[str, ...]):
    """Per trial: un-normalised inputs ``(T, 3F+2)`` and targets ``(T, 3R)`` in the model frame."""
    out = []
    for kp, mk, h, m in zip(pairs.keypoints_world_m, pairs.markers_world_m, pairs.height_m, pairs.mass_kg):
        x, mid = S.raw_features(kp, h, m, feature_names)  # the streaming input, in NumPy float64
        y = ((yup_from_world(mk) - mid[:, None]) / h).reshape(len(kp), -1)
        out.append((x, y))
    return out


def _split(io, val_fraction: float):
    """Whole trials to validation when there are several, else the last frames of each trial."""
    if len(io) >= 2 and val_fraction > 0:
        n_val = max(1, round(val_fraction * len(io)))
        return io[:-n_val], io[-n_val:]
    train, val = [], []
    for x, y in io:
        cut = int(round(len(x) * (1 - val_fraction)))
        train.append((x[:cut], y[:cut]))
        if cut < len(x):
            val.append((x[cut:], y[cut:]))
    return train, val


def _masked_run(net, params, carry, x, y):
    """Run a ``(B, W, D)`` batch from ``carry``: ``-> (carry, squared error (W,), counted values (W,))``,
    summed over the batch and outputs; NaN inputs are zeroed, NaN targets masked."""
    valid_x = jnp.all(jnp.isfinite(x), axis=-1, keepdims=True)
    mask = valid_x & jnp.isfinite(y)
    x = jnp.where(valid_x, x, 0.0)
    y = jnp.where(mask, y, 0.0)

    def body(c, xt):
        c, yt = net.apply({"params": params}, c, xt)
        return c, yt

    carry, pred = jax.lax.scan(body, carry, jnp.moveaxis(x, 1, 0))
    err = jnp.where(mask, jnp.moveaxis(pred, 0, 1) - y, 0.0)
    return carry, jnp.sum(err**2, axis=(0, 2)), jnp.sum(mask, axis=(0, 2))


@full_f32
def _loss_fn(net, params, x, y):
    """Masked MSE of a ``(B, W, D)`` batch run from a zero state."""
    zero = S.zero_carry(net.num_layers, net.hidden, (x.shape[0],), x.dtype)
    _, sse, n = _masked_run(net, params, zero, x, y)
    return jnp.sum(sse) / jnp.maximum(jnp.sum(n), 1)


@partial(jax.jit, static_argnums=0)
@full_f32
def _val_chunk(net, params, carry, xy):
    """One chunk of a validation segment, time-major ``x (W, D)``, ``y (W, 3R)``, carrying the LSTM
    state: ``-> (carry, (squared error (W,), counted values (W,)))``. Trailing NaN padding counts 0."""
    x, y = xy
    carry, sse, n = _masked_run(net, params, carry, x[None], y[None])
    return carry, (sse, n)


def validation_loss(net, params, segments) -> float:
    """Masked MSE over whole validation segments ``[(x (T, D), y (T, 3R)), ...]`` (normalised
    inputs), each run from a zero state as streaming inference does, in padded chunks
    (:func:`humar_jax.chunks.scan_chunks`): a few compilations whatever the segment lengths."""
    tot, cnt = 0.0, 0
    for x, y in segments:
        xy = (np.asarray(x, np.float32), np.asarray(y, np.float32))
        zero = S.zero_carry(net.num_layers, net.hidden, (1,))
        _, (sse, n) = scan_chunks(lambda c, v: _val_chunk(net, params, c, v), zero, xy,
                                  S.CHUNK_FRAMES, np.nan, S.MIN_CHUNK_FRAMES)
        if sse is not None:
            tot += float(np.sum(sse, dtype=np.float64))
            cnt += int(np.sum(n))
    return tot / cnt if cnt else math.nan


#: Adam behind global-norm clipping; the learning rate is a traced hyper-parameter (set in the
#: optimiser state), so the jitted step below is built once and reused by every :func:`train` call.
_OPTIMISER = optax.chain(optax.clip_by_global_norm(1.0), optax.inject_hyperparams(optax.adam)(learning_rate=1e-3))


@partial(jax.jit, static_argnums=0)
def _train_step(net, params, opt_state, x, y):
    loss, grads = jax.value_and_grad(lambda p: _loss_fn(net, p, x, y))(params)
    updates, opt_state = _OPTIMISER.update(grads, opt_state, params)
    return optax.apply_updates(params, updates), opt_state, loss


def train(
    pairs: Pairs,
    feature_names: tuple[str, ...] = A.LOWER_FEATURES,
    config: TrainConfig | None = None,
    checkpoint_dir: str | Path | None = None,
    name: str = "custom",
    progress: bool = True,
):
    """Fit one augmenter part. Returns ``(part, history)``.

    ``history`` is a dict of per-epoch lists ``train_loss``, ``val_loss`` (normalised MSE) and
    ``val_rmse_mm``. With ``checkpoint_dir``, ``best.msgpack``/``best.json`` (lowest validation loss)
    and ``last.msgpack``/``last.json`` are written there every epoch, recording ``pairs.rate_hz``
    as the model's ``training_rate_hz``. In memory, run the part at its rate with
    ``Augmenter((part,), training_rate_hz=pairs.rate_hz)``.
    """
    config = config or default_config()
    feature_names = tuple(feature_names)
    missing = [n for n in {"RHip", "LHip", *feature_names} if n not in HALPE26.names]
    if missing:
        raise ConfigError(f"unknown keypoint names {missing}; use HALPE26 / Pose2Sim names")
    io = _raw_io(pairs, feature_names)
    dead = [n for i, n in enumerate(feature_names) if not any(np.isfinite(x[:, 3 * i]).any() for x, _ in io)]
    if dead:
        raise ConfigError(f"input keypoints {', '.join(dead)} are missing from every training frame")
    train_io, val_io = _split(io, config.val_fraction)
    x_all = np.concatenate([x for x, _ in train_io])
    mean = np.nanmean(x_all, axis=0)
    std = np.nanstd(x_all, axis=0)
    std = np.where(std > 1e-6, std, 1.0)  # a single subject: constant height and mass
    norm = [((x - mean) / std, y) for x, y in train_io]
    lengths = np.array([len(x) for x, _ in norm])
    window = int(min(config.window, lengths.max()))
    usable = np.flatnonzero(lengths >= window)
    if usable.size == 0 or window < 2:
        raise ConfigError(f"training trials are too short for windows of {config.window} frames")
    net = A.AugmenterLSTM(config.num_layers, 3 * len(pairs.marker_names), config.hidden)
    key = jax.random.PRNGKey(config.seed)
    params = net.init(key, S.zero_carry(net.num_layers, net.hidden, (1,)), jnp.zeros((1, x_all.shape[1])))["params"]
    opt_state = _OPTIMISER.init(params)
    opt_state[1].hyperparams["learning_rate"] = jnp.asarray(config.learning_rate, jnp.float32)
    rng = np.random.default_rng(config.seed)
    mean_h = float(np.mean(pairs.height_m))

    def batch():
        trials = rng.choice(usable, size=config.batch_size)
        xs, ys = [], []
        for t in trials:
            s = rng.integers(0, lengths[t] - window + 1)
            xs.append(norm[t][0][s : s + window])
            ys.append(norm[t][1][s : s + window])
        return jnp.asarray(np.stack(xs), jnp.float32), jnp.asarray(np.stack(ys), jnp.float32)

    def validate(p):
        return validation_loss(net, p, [((x - mean) / std, y) for x, y in val_io]) if val_io else math.nan

    history = {"train_loss": [], "val_loss": [], "val_rmse_mm": []}
    best = math.inf
    ckpt = Path(checkpoint_dir) if checkpoint_dir is not None else None
    from tqdm.auto import tqdm

    bar = tqdm(range(config.epochs), desc=f"augmenter {name}", disable=not progress, unit="epoch")
    for _epoch in bar:
        losses = []
        for _ in range(config.steps_per_epoch):
            params, opt_state, loss = _train_step(net, params, opt_state, *batch())
            losses.append(float(loss))
            interrupts.checkpoint()
        tl, vl = float(np.mean(losses)), validate(params)
        history["train_loss"].append(tl)
        history["val_loss"].append(vl)
        history["val_rmse_mm"].append(math.sqrt(3 * vl) * mean_h * 1e3 if math.isfinite(vl) else math.nan)
        bar.set_postfix(train=f"{tl:.2e}", val=f"{vl:.2e}", rmse_mm=f"{history['val_rmse_mm'][-1]:.1f}")
        part = _make_part(params, mean, std, name, feature_names, pairs.marker_names, config)
        if ckpt is not None:
            save_checkpoint(ckpt / "last", part, history, pairs.rate_hz)
            score = vl if math.isfinite(vl) else tl
            if score < best:
                best = score
                save_checkpoint(ckpt / "best", part, history, pairs.rate_hz)
    return _make_part(params, mean, std, name, feature_names, pairs.marker_names, config), history


def _make_part(params, mean, std, name, feature_names, marker_names, config) -> A.AugmenterPart:
    return A.AugmenterPart(
        params=jax.tree.map(jnp.asarray, params),
        mean=jnp.asarray(mean, jnp.float32),
        std=jnp.asarray(std, jnp.float32),
        name=name,
        feature_names=tuple(feature_names),
        response_names=tuple(marker_names),
        num_layers=config.num_layers,
        hidden=config.hidden,
    )


def save_checkpoint(stem: str | Path, part: A.AugmenterPart, history: dict | None = None,
                    training_rate_hz: float = A.TRAINING_RATE_HZ) -> Path:
    """Write ``stem.msgpack`` (params, mean, std) and ``stem.json`` (names, architecture, the
    training data's frame rate ``training_rate_hz``, history): both or neither (one staged write)."""
    stem = Path(stem)
    state = {"params": jax.tree.map(np.asarray, part.params), "mean": np.asarray(part.mean), "std": np.asarray(part.std)}
    meta = {
        "name": part.name,
        "feature_names": list(part.feature_names),
        "response_names": list(part.response_names),
        "num_layers": part.num_layers,
        "hidden": part.hidden,
        "training_rate_hz": check_rate_hz("the training rate", training_rate_hz),
        "history": history or {},
    }
    with staged(stem.with_suffix(".msgpack"), stem.with_suffix(".json")) as (blob_tmp, meta_tmp):
        blob_tmp.write_bytes(serialization.to_bytes(state))
        meta_tmp.write_text(json.dumps(meta, indent=1) + "\n", encoding="utf-8")
    return stem.with_suffix(".msgpack")


def load_trained(path: str | Path) -> A.Augmenter:
    """Load a checkpoint written by :func:`train` (``.msgpack`` path, its stem, or a folder with ``best``).

    The augmenter's ``training_rate_hz`` is the checkpoint's; one written before the key existed
    loads as :data:`~humar_jax.augmenter.spec.TRAINING_RATE_HZ` (60 Hz), as those versions assumed."""
    p = Path(path)
    if p.is_dir():
        p = p / "best"
    stem = p.with_suffix("")
    meta_path, blob_path = stem.with_suffix(".json"), stem.with_suffix(".msgpack")
    if not meta_path.is_file() or not blob_path.is_file():
        raise InputFileError(f"no augmenter checkpoint at {stem} (.json + .msgpack)")
    meta = json.loads(meta_path.read_text())
    state = serialization.msgpack_restore(blob_path.read_bytes())
    part = A.AugmenterPart(
        params=jax.tree.map(jnp.asarray, state["params"]),
        mean=jnp.asarray(state["mean"], jnp.float32),
        std=jnp.asarray(state["std"], jnp.float32),
        name=meta["name"],
        feature_names=tuple(meta["feature_names"]),
        response_names=tuple(meta["response_names"]),
        num_layers=int(meta["num_layers"]),
        hidden=int(meta["hidden"]),
    )
    rate = meta.get("training_rate_hz", A.TRAINING_RATE_HZ)
    return A.Augmenter(parts=(part,), training_rate_hz=rate, source=str(stem))
