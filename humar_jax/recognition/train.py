"""Training one label group's recogniser: optax Adam with cosine decay, whole epochs as one jitted
``lax.scan`` over batches, validation and early stopping, deterministic seeds, resumable.

Windows are gathered inside the jitted step from the split's frame array (:class:`~humar_jax.
recognition.data.Frames`): a batch is a set of window-end indices, so an epoch over 150k windows
moves 150k int32 to the device, not 150k x 20 x 22 floats. Per-step variants are supervised at every
valid frame of the window (pads and NaN frames excluded); ``"act"`` at the window's last frame.
The epoch's batches come from a NumPy permutation seeded by ``seed + epoch`` (a resumed run draws
the same batches), dropout from ``jax.random.fold_in(key(seed), epoch)``.

Data parallelism (``train_group(devices=N)``, ``humar train --devices``): each step's batch of
window ends is split over a 1-D ``"data"`` mesh of ``N`` devices (:mod:`humar_jax.devices`), the
frames, parameters and optimiser state replicated; the same jitted epoch then runs as one SPMD
program whose gradient mean the compiler all-reduces. The batches, the dropout draws (JAX's
partitionable threefry) and so the loss curve are those of one device, to float rounding of the
reductions' order (``tests/test_sharding.py``). The batch must split evenly: a batch size not a
multiple of ``N`` is refused, not padded (padded windows would change the mean).
"""

from __future__ import annotations

import functools
import math
import time
from dataclasses import dataclass

import jax
import jax.numpy as jnp
import numpy as np

from humar_jax.errors import ConfigError
from humar_jax.recognition.data import Frames, window_index


@dataclass(frozen=True)
class TrainConfig:
    """Attributes:
        epochs: most epochs (each sees every training window once, in random order).
        batch_size: windows per step.
        learning_rate: Adam's initial rate, cosine-decayed to 0 over ``epochs`` (paper: 1e-4).
        seed: initialisation, batch order and dropout.
        patience: stop after this many epochs without a better validation accuracy (0: never).
        class_weights: weight each class's loss by ``1 / frequency`` (normalised to mean 1), for the
            short transitory labels.
        stride: train on every ``stride``-th window end (neighbouring windows overlap by N - 1 frames).
        time_scale: augmentation (0: off): each training window is read at a random playback speed
            ``s`` with ``log s`` uniform in ``+-log(1 + time_scale)`` (frame ``end - round(s k)`` for
            ``k = N-1 .. 0``, labels read alongside; frames before the trial's start are masked).
        noise: augmentation (0: off): Gaussian noise of this SD (in normalised units, i.e. per-feature
            training SDs) added to every input frame of a training window.
    """

    epochs: int = 60
    batch_size: int = 256
    learning_rate: float = 1e-4
    seed: int = 0
    patience: int = 10
    class_weights: bool = False
    stride: int = 1
    time_scale: float = 0.0
    noise: float = 0.0

    def validate(self) -> "TrainConfig":
        from humar_jax.validate import check_count

        check_count("epochs", self.epochs, 1, 1_000_000)
        check_count("batch size", self.batch_size, 1, 1 << 20)
        check_count("patience", self.patience, 0, 1_000_000)
        check_count("stride", self.stride, 1, 10_000)
        if not (isinstance(self.learning_rate, float) and 0 < self.learning_rate < 1 and math.isfinite(self.learning_rate)):
            raise ConfigError(f"the learning rate must be in (0, 1), got {self.learning_rate!r}")
        for name, v, hi in (("the speed augmentation (--time-scale)", self.time_scale, 1.0),
                            ("the noise augmentation (--noise)", self.noise, 10.0)):
            if not (isinstance(v, (int, float)) and math.isfinite(v) and 0 <= v <= hi):
                raise ConfigError(f"{name} must be in [0, {hi}], got {v!r}")
        return self


def class_weights_of(frames: Frames, num_classes: int) -> np.ndarray:
    """``(C,)`` inverse class frequencies over the valid labelled frames, mean 1 over present classes."""
    y = frames.y[frames.valid & (frames.y >= 0)]
    counts = np.bincount(y, minlength=num_classes).astype(np.float64)
    w = np.where(counts > 0, 1.0 / np.maximum(counts, 1), 0.0)
    return (w / w[counts > 0].mean()).astype(np.float32)


def _gather(x, y, valid, ends, window: int):
    idx = window_index(ends, window)
    return x[idx], y[idx], valid[idx] & (y[idx] >= 0)


def trial_starts(frames: Frames) -> np.ndarray:
    """``(M,)``: for every frame index (pads included), the index of its trial's first real frame."""
    out = np.zeros(len(frames.x), np.int32)
    first = np.full(len(frames.names), len(frames.x), np.int64)
    last = np.full(len(frames.names), -1, np.int64)
    np.minimum.at(first, frames.trial_of, frames.ends)
    np.maximum.at(last, frames.trial_of, frames.ends)
    for f, l in zip(first, last):
        if l >= f:
            out[f - (frames.window - 1): l + 1] = f
    return out


def _augmented(x, y, valid, first, ends, key, window: int, time_scale: float, noise: float):
    """:func:`_gather` with the playback-speed and noise augmentations of :class:`TrainConfig`."""
    k_s, k_n = jax.random.split(key)
    back = jnp.arange(window - 1, -1, -1, dtype=jnp.float32)
    if time_scale > 0:
        lim = math.log1p(time_scale)
        s = jnp.exp(jax.random.uniform(k_s, (ends.shape[0], 1), minval=-lim, maxval=lim))
        idx = ends[:, None] - jnp.round(s * back[None]).astype(jnp.int32)
    else:
        idx = window_index(ends, window)
    inside = idx >= first[ends][:, None]
    idx = jnp.maximum(idx, 0)
    xb, yb = x[idx], y[idx]
    if noise > 0:
        xb = xb + noise * jax.random.normal(k_n, xb.shape, xb.dtype)
    return xb, yb, valid[idx] & (yb >= 0) & inside


def make_optimizer(config: TrainConfig, steps_per_epoch: int):
    import optax

    schedule = optax.cosine_decay_schedule(config.learning_rate, decay_steps=max(1, config.epochs * steps_per_epoch))
    return optax.adam(schedule)


_EPOCH_STATIC = ("model_config", "optimizer", "time_scale", "noise", "batch_sharding")


def _epoch_kernel(params, opt_state, key, batches, x, y, valid, first, weights, *, model_config, optimizer,
                  time_scale=0.0, noise=0.0, batch_sharding=None):
    """One epoch: ``batches (S, B)`` window ends -> ``(params, opt_state, mean loss)``. With
    ``batch_sharding`` (a NamedSharding over ``"data"``) each step's ends are constrained to it."""
    import optax

    from humar_jax.recognition.losses import loss_fn
    from humar_jax.recognition.model import ActionTransformer

    apply = ActionTransformer(model_config).apply

    def step(carry, ends):
        p, s, i = carry
        if batch_sharding is not None:
            ends = jax.lax.with_sharding_constraint(ends, batch_sharding)
        k = jax.random.fold_in(key, i)
        if time_scale > 0 or noise > 0:
            xb, yb, vb = _augmented(x, y, valid, first, ends, jax.random.fold_in(k, 1), model_config.window,
                                    time_scale, noise)
        else:
            xb, yb, vb = _gather(x, y, valid, ends, model_config.window)
        (loss, _), g = jax.value_and_grad(loss_fn, has_aux=True)(p, apply, model_config, xb, yb, k, weights, vb)
        updates, s = optimizer.update(g, s, p)
        return (optax.apply_updates(p, updates), s, i + 1), loss

    (params, opt_state, _), losses = jax.lax.scan(step, (params, opt_state, 0), batches)
    return params, opt_state, jnp.mean(losses)


_epoch = jax.jit(_epoch_kernel, static_argnames=_EPOCH_STATIC, donate_argnums=(0, 1))


@functools.lru_cache(maxsize=8)
def _epoch_on(mesh):
    """:func:`_epoch_kernel` jitted for ``mesh``: every output replicated (parameters, optimiser
    state and the loss identical on every device, also across hosts)."""
    from humar_jax.devices import replicated

    return jax.jit(_epoch_kernel, static_argnames=_EPOCH_STATIC, donate_argnums=(0, 1),
                   out_shardings=replicated(mesh))


def _predict_kernel(params, ends, x, *, model_config):
    from humar_jax.recognition.model import predict_last

    return predict_last(params, model_config, x[window_index(ends, model_config.window)])


_predict_ends = jax.jit(_predict_kernel, static_argnames=("model_config",))


@functools.lru_cache(maxsize=8)
def _predict_on(mesh):
    from humar_jax.devices import replicated

    return jax.jit(_predict_kernel, static_argnames=("model_config",), out_shardings=replicated(mesh))


def online_probs(params, model_config, frames: Frames, batch: int = 4096, ends: np.ndarray | None = None,
                 devices=None) -> np.ndarray:
    """``(W, C)`` class probabilities at every window end (the online label at each real frame),
    in fixed-size jitted batches (the last one padded): frames after ``t`` never enter.
    ``devices`` (:mod:`humar_jax.devices`): the batch split over that many devices (``batch``
    rounded up to a multiple of their number), frames and parameters replicated."""
    from humar_jax import devices as DV

    mesh = DV.resolve(devices)
    ends = frames.ends if ends is None else np.asarray(ends, np.int32)
    if mesh is None:
        x, predict, put = jnp.asarray(frames.x), _predict_ends, jnp.asarray
    else:
        batch = DV.padded_length(batch, mesh.devices.size)
        x, params = DV.replicate((np.asarray(frames.x), params), mesh)
        predict, sh = _predict_on(mesh), DV.batch_sharding(mesh)

        def put(e):
            return DV.put(e, sh)
    out = []
    for a in range(0, len(ends), batch):
        e = ends[a:a + batch]
        n = len(e)
        e = np.concatenate([e, np.full(batch - n, e[-1], np.int32)]) if n < batch else e
        out.append(np.asarray(predict(params, put(e), x, model_config=model_config))[:n])
    return np.concatenate(out) if out else np.zeros((0, model_config.num_classes), np.float32)


def evaluate_frames(params, model_config, frames: Frames, devices=None) -> dict:
    """Online accuracy and mean cross-entropy at the labelled real frames of a split (``devices``:
    :func:`online_probs`)."""
    probs = online_probs(params, model_config, frames, devices=devices)
    y = frames.y[frames.ends]
    keep = y >= 0
    p_true = probs[keep, y[keep]]
    return dict(acc=float(np.mean(np.argmax(probs[keep], -1) == y[keep])) if keep.any() else float("nan"),
                loss=float(np.mean(-np.log(np.maximum(p_true, 1e-12)))) if keep.any() else float("nan"))


def _check_mesh(devices, B: int, batch_size: int, windows: int):
    """The data mesh of ``devices`` (``None``: one device), or a ConfigError when the batch does not
    split over it."""
    from humar_jax import devices as DV

    mesh = DV.resolve(devices)
    if mesh is not None and B % mesh.devices.size:
        why = (f"the batch size {batch_size}" if B == batch_size else
               f"the batch ({windows} training windows, fewer than the batch size {batch_size})")
        raise ConfigError(f"{why} does not split over {mesh.devices.size} devices: use a multiple of "
                          f"{mesh.devices.size} (--batch) or another device count (--devices)")
    return mesh


def train_group(train: Frames, val: Frames | None, model_config, config: TrainConfig = TrainConfig(),
                resume: dict | None = None, progress: bool = True, desc: str = "train",
                on_epoch=None, devices=None) -> tuple[dict, dict, dict]:
    """Train one group's model on normalised ``train`` frames, early-stopped on ``val``.

    Args:
        model_config: :class:`humar_jax.recognition.model.ModelConfig` (its ``window`` must be the
            frames'; ``num_inputs`` / ``num_classes`` theirs).
        resume: a ``train_state`` returned by an earlier call (continues from its epoch).
        on_epoch: called as ``on_epoch(params, state, history)`` after every epoch (checkpoints).
        devices: data parallelism over a ``"data"`` mesh (:mod:`humar_jax.devices`: ``N``, ``"all"``
            or a Mesh; ``None``: the :func:`humar_jax.devices.default_devices` in force, else one
            device, the single-device program unchanged). The batch size must be a multiple of
            the device count. Validation runs over the same devices. Not part of ``config``: the
            result does not depend on it beyond float rounding, and a checkpoint resumes on any.
    Returns:
        ``(best params, history, train_state)``: history lists per-epoch ``loss``, ``val_acc``,
        ``val_loss`` and ``seconds``, and ``best_epoch``; train_state holds what resuming needs.
    """
    from humar_jax import interrupts
    from humar_jax.recognition.model import init_params

    config.validate()
    if model_config.window != train.window:
        raise ConfigError(f"the model's window ({model_config.window}) is not the frames' ({train.window})")
    if model_config.num_inputs != train.x.shape[1]:
        raise ConfigError(f"the model takes {model_config.num_inputs} inputs, the frames have {train.x.shape[1]}")
    ends = train.ends[train.valid[train.ends] & (train.y[train.ends] >= 0)][:: config.stride]
    B = min(config.batch_size, len(ends))
    steps = len(ends) // B
    if steps == 0:
        raise ConfigError("no labelled training window")
    mesh = _check_mesh(devices, B, config.batch_size, len(ends))
    optimizer = make_optimizer(config, steps)
    x, y, valid = jnp.asarray(train.x), jnp.asarray(train.y), jnp.asarray(train.valid)
    first = jnp.asarray(trial_starts(train))
    weights = jnp.asarray(class_weights_of(train, model_config.num_classes) if config.class_weights
                          else np.ones(model_config.num_classes, np.float32))
    epoch_fn, put_batches, shard_kw = _epoch, jnp.asarray, {}
    if mesh is not None:  # batches split over "data", the rest replicated; one device: as before
        from humar_jax import devices as DV

        x, y, valid, first, weights = DV.replicate(
            tuple(np.asarray(a) for a in (x, y, valid, first, weights)), mesh)
        epoch_fn, shard_kw = _epoch_on(mesh), dict(batch_sharding=DV.batch_sharding(mesh))
        put_batches = functools.partial(DV.put, sharding=DV.batch_sharding(mesh, axis=1))
    key = jax.random.key(config.seed)
    if resume is None:
        params = init_params(model_config, jax.random.fold_in(key, 10**6))
        opt_state = optimizer.init(params)
        history = dict(loss=[], val_acc=[], val_loss=[], seconds=[], best_epoch=-1, best_val_acc=-1.0)
        best = params
        start = 0
    else:
        from flax import serialization

        params = jax.tree.map(jnp.asarray, resume["params"])
        opt_state = serialization.from_state_dict(optimizer.init(params), resume["opt_state"])
        history, start = resume["history"], int(resume["epoch"])
        best = jax.tree.map(jnp.asarray, resume["best_params"])
    if mesh is not None:
        params, opt_state, best = DV.replicate(jax.tree.map(np.asarray, (params, opt_state, best)), mesh)
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=config.epochs, initial=start, unit="epoch", desc=desc)
    for epoch in range(start, config.epochs):
        interrupts.checkpoint()
        t0 = time.perf_counter()
        perm = np.random.default_rng(config.seed + epoch).permutation(ends)[: steps * B].reshape(steps, B)
        params, opt_state, loss = epoch_fn(params, opt_state, jax.random.fold_in(key, epoch), put_batches(perm),
                                           x, y, valid, first, weights, model_config=model_config, optimizer=optimizer,
                                           time_scale=float(config.time_scale), noise=float(config.noise), **shard_kw)
        history["loss"].append(float(loss))
        if val is not None:
            ev = evaluate_frames(params, model_config, val, devices=1 if mesh is None else mesh)
            history["val_acc"].append(ev["acc"])
            history["val_loss"].append(ev["loss"])
            improved = ev["acc"] > history["best_val_acc"]
        else:
            improved = True
        if improved:
            best = jax.tree.map(lambda a: a.copy(), params)
            history["best_epoch"], history["best_val_acc"] = epoch, history["val_acc"][-1] if val is not None else -1.0
        history["seconds"].append(time.perf_counter() - t0)
        state = dict(params=params, opt_state=opt_state, best_params=best, history=history, epoch=epoch + 1)
        if on_epoch is not None:
            on_epoch(best, state, history)
        if bar is not None:
            bar.set_postfix(loss=f"{float(loss):.3f}", val_acc=f"{history['val_acc'][-1]:.3f}" if val is not None else "-")
            bar.update(1)
        if config.patience and val is not None and epoch - history["best_epoch"] >= config.patience:
            break
    if bar is not None:
        bar.close()
    return best, history, dict(params=params, opt_state=opt_state, best_params=best, history=history,
                               epoch=len(history["loss"]))
