"""Command decoders against independent references: the vote buffer against a plain NumPy
re-implementation of the paper's rule on random label streams; the CUSUM decoder against a NumPy
float64 re-implementation on random probabilities, and hand-worked cases (a clean step change is
confirmed after the expected number of frames, a single-frame glitch never is, the refractory time
holds a change back); the HMM filter's posterior against a float64 forward algorithm (dense matrix
product, normalised each step) on random and on long, near-zero probability sequences, its
confirmation timing against hand-worked numbers and the two-class log-odds recursion in closed
form; one interface under jit, vmap (worlds and configs) and scan."""

from __future__ import annotations

import collections
import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from humar_jax.errors import ConfigError
from humar_jax.robot import decoders as D


def _probs_for_labels(labels, C, rng, peak=0.7):
    """``(T, C)`` random probabilities whose argmax is ``labels``."""
    p = rng.dirichlet(np.full(C, 0.5), size=len(labels)) * (1 - peak)
    p[np.arange(len(labels)), labels] += peak
    return p.astype(np.float32)


def _vote_reference(labels, frames, C, threshold):
    """The paper's rule, plainly: the last ``frames`` labels; the most frequent (lowest index on a
    tie) is confirmed when its count exceeds ``threshold x frames``; else the last one is held."""
    buf = collections.deque([-1] * frames, maxlen=frames)
    confirmed, out = -1, []
    for y in labels:
        buf.append(int(y))
        counts = [sum(1 for b in buf if b == c) for c in range(C)]
        best = max(range(C), key=lambda c: (counts[c], -c))
        if counts[best] > threshold * frames:
            confirmed = best
        out.append(confirmed)
    return np.array(out)


def _cusum_reference(probs, cfg: D.CusumConfig):
    """The CUSUM decoder in float64 NumPy, written from the module docstring."""
    p = np.maximum(np.asarray(probs, np.float64), cfg.prob_floor)
    logp = np.log(p)
    T, C = p.shape
    S, confirmed, since, out = np.zeros(C), -1, 1e4, []
    for t in range(T):
        e = np.empty(C)
        for c in range(C):
            e[c] = logp[t, c] - np.max(np.delete(logp[t], c))
        e = np.clip(e, -cfg.evidence_clip_nats, cfg.evidence_clip_nats)
        raw = np.maximum(0.0, S + e - cfg.drift_nats)
        since = min(since + 1.0 / cfg.frame_rate_hz, 1e4)
        cand = [c for c in range(C) if raw[c] >= cfg.threshold_nats and c != confirmed]
        if cand and since >= cfg.refractory_s - 1e-6:
            confirmed = max(cand, key=lambda c: (raw[c], -c))
            S, since = np.zeros(C), 0.0
        else:
            S = np.minimum(raw, cfg.threshold_nats)
        out.append(confirmed)
    return np.array(out)


_decode = jax.jit(D.decode)


@pytest.mark.parametrize("buffer_s, threshold, C", [(2.0, 0.5, 7), (0.5, 0.6, 10), (3.0, 0.9, 4), (1.0, 0.0, 3)])
def test_vote_equals_numpy_rule(buffer_s, threshold, C):
    rng = np.random.default_rng(int(buffer_s * 10 + C))
    cfg = D.VoteConfig(threshold=threshold, buffer_s=buffer_s)
    # piecewise-constant streams with noise, so labels do get confirmed and change
    for _ in range(3):
        base = np.repeat(rng.integers(0, C, 12), rng.integers(3, 30, 12))
        labels = np.where(rng.random(base.size) < 0.25, rng.integers(0, C, base.size), base)
        got = np.asarray(_decode(cfg, _probs_for_labels(labels, C, rng)))
        np.testing.assert_array_equal(got, _vote_reference(labels, cfg.buffer_frames, C, threshold))


@pytest.mark.parametrize("threshold_nats, clip, drift, refractory_s",
                         [(5.0, 2.0, 0.0, 0.5), (3.0, 1.0, 0.2, 0.0), (8.0, 3.0, 0.5, 1.0)])
def test_cusum_equals_float64_reference(threshold_nats, clip, drift, refractory_s):
    rng = np.random.default_rng(7)
    cfg = D.CusumConfig(threshold_nats=threshold_nats, evidence_clip_nats=clip, drift_nats=drift,
                        refractory_s=refractory_s)
    C = 6
    base = np.repeat(rng.integers(0, C, 20), rng.integers(1, 15, 20))
    labels = np.where(rng.random(base.size) < 0.2, rng.integers(0, C, base.size), base)
    probs = np.stack([rng.dirichlet(np.full(C, 0.4) + 4.0 * np.eye(C)[y]) for y in labels]).astype(np.float32)
    got = np.asarray(_decode(cfg, probs))
    ref = _cusum_reference(probs, cfg)
    np.testing.assert_array_equal(got, ref)
    assert len(set(ref.tolist())) > 2  # the stream did exercise confirmations


def _confident(labels, C, top=0.9):
    p = np.full((len(labels), C), (1 - top) / (C - 1), np.float32)
    p[np.arange(len(labels)), labels] = top
    return p


def test_clean_step_confirmed_after_expected_frames():
    C = 3
    labels = np.r_[np.zeros(30, int), np.ones(30, int)]
    probs = _confident(labels, C)  # log(0.9 / 0.05) = 2.89 nats per frame, clipped
    cus = D.CusumConfig(threshold_nats=5.0, evidence_clip_nats=2.0)
    out = np.asarray(_decode(cus, probs))
    n = cus.frames_to_confirm()
    assert n == 3  # ceil(5 / 2)
    assert (out[:n - 1] == -1).all() and out[n - 1] == 0
    assert (out[30:30 + n - 1] == 0).all() and (out[30 + n - 1:] == 1).all()  # 0.2 s after the change
    vote = D.paper_vote_config()
    out = np.asarray(_decode(vote, probs))
    # 2 s x 10 Hz = 20 frames; the new label must fill > 10 of them: the 11th frame, 1.0 s later
    assert (out[30:40] == 0).all() and (out[40:] == 1).all()


@pytest.mark.parametrize("cfg", [D.CusumConfig(), D.CusumConfig(threshold_nats=2.5, evidence_clip_nats=2.4),
                                 D.CusumConfig(refractory_s=0.0, drift_nats=0.0), D.paper_vote_config(),
                                 D.VoteConfig(threshold=0.5, buffer_s=0.3)])
def test_single_frame_glitch_never_confirmed(cfg):
    C = 4
    labels = np.zeros(60, int)
    labels[[10, 20, 21 + 1, 30, 45, 59]] = [1, 2, 3, 1, 3, 2]  # isolated wrong frames, even at the end
    out = np.asarray(_decode(cfg, _confident(labels, C, top=0.999)))  # as confident as it gets
    assert set(out.tolist()) <= {-1, 0}
    assert out[-1] == 0


def test_cusum_run_length_and_refractory():
    C, cfg = 3, D.CusumConfig(threshold_nats=5.0, evidence_clip_nats=2.0, refractory_s=1.0)
    two = np.zeros(40, int)
    two[20:22] = 1  # 2 frames: 4 nats < 5, not confirmed
    assert 1 not in np.asarray(_decode(cfg, _confident(two, C)))
    three = np.zeros(40, int)
    three[20:23] = 1
    assert np.asarray(_decode(cfg, _confident(three, C)))[22] == 1
    # a change 0.3 s after a confirmation waits for the 1.0 s refractory time
    early = np.r_[np.zeros(3, int), np.ones(20, int)]
    out = np.asarray(_decode(cfg, _confident(early, C)))
    assert out[2] == 0 and (out[3:12] == 0).all() and out[12] == 1  # confirmed 1.0 s after frame 2


def test_one_interface_jit_vmap_scan():
    rng = np.random.default_rng(3)
    C, T, W = 5, 80, 4
    labels = np.repeat(rng.integers(0, C, (W, 8)), 10, axis=1)
    probs = np.stack([_probs_for_labels(l, C, rng) for l in labels])
    for cfg in (D.paper_vote_config(), D.CusumConfig()):
        state = D.init(cfg, C)
        step = jax.jit(D.step)
        loop = []
        for t in range(T):
            state, y = step(cfg, state, probs[0, t])
            loop.append(int(y))
        batched = np.asarray(jax.jit(jax.vmap(D.decode, (None, 0)))(cfg, probs))
        np.testing.assert_array_equal(batched[0], loop)
        for w in range(W):
            np.testing.assert_array_equal(batched[w], np.asarray(_decode(cfg, probs[w])))
    # a batch of configs (traced thresholds) in one call, without recompiling per value
    h = jnp.array([3.0, 5.0, 9.0])
    cfgs = D.CusumConfig(threshold_nats=h, evidence_clip_nats=jnp.full(3, 2.0), drift_nats=jnp.zeros(3),
                         refractory_s=jnp.full(3, 0.5), prob_floor=jnp.full(3, 1e-6))
    out = np.asarray(jax.jit(jax.vmap(D.decode, (0, None)))(cfgs, probs[1]))
    for i, hi in enumerate([3.0, 5.0, 9.0]):
        np.testing.assert_array_equal(out[i], np.asarray(_decode(D.CusumConfig(threshold_nats=hi), probs[1])))
    thr = jnp.array([0.5, 0.8])
    out = np.asarray(jax.jit(jax.vmap(D.decode, (0, None)))(D.VoteConfig(threshold=thr), probs[1]))
    np.testing.assert_array_equal(out[1], _vote_reference(probs[1].argmax(1), 20, C, 0.8))


def _hmm_reference(probs, cfg: D.HmmConfig):
    """The HMM forward filter in float64 NumPy: a dense (C, C) transition matrix, the forward
    product, the scaled likelihoods, renormalised every frame; and the confirmation rule."""
    p = np.maximum(np.asarray(probs, np.float64), cfg.prob_floor)
    T, C = p.shape
    q = cfg.switch_rate_per_s / cfg.frame_rate_hz
    A = np.full((C, C), q / (C - 1))
    np.fill_diagonal(A, 1.0 - q)
    prior = np.full(C, 1.0 / C) if cfg.class_prior is None else np.asarray(cfg.class_prior, np.float64)
    alpha, confirmed, since, post, out = np.full(C, 1.0 / C), -1, 1e4, [], []
    for t in range(T):
        alpha = (alpha @ A) * (p[t] / prior) ** cfg.temperature
        alpha = alpha / alpha.sum()
        since = min(since + 1.0 / cfg.frame_rate_hz, 1e4)
        cand = [c for c in range(C) if alpha[c] >= cfg.threshold and c != confirmed]
        if cand and since >= cfg.refractory_s - 1e-6:
            confirmed, since = max(cand, key=lambda c: (alpha[c], -c)), 0.0
        post.append(alpha)
        out.append(confirmed)
    return np.array(post), np.array(out)


_hmm_post = jax.jit(D.hmm_log_posterior)


@pytest.mark.parametrize("cfg", [D.HmmConfig(threshold=0.9, switch_rate_per_s=0.5, temperature=1.0, prob_floor=1e-3),
                                 D.HmmConfig(threshold=0.7, switch_rate_per_s=2.0, temperature=0.5, prob_floor=1e-6,
                                             refractory_s=0.0, class_prior=(1.0, 2.0, 1.0, 4.0, 2.0)),
                                 D.HmmConfig(threshold=0.6, switch_rate_per_s=0.1, temperature=2.0, prob_floor=0.05,
                                             refractory_s=1.0)])
def test_hmm_equals_float64_forward(cfg):
    rng = np.random.default_rng(11)
    C = 5
    base = np.repeat(rng.integers(0, C, 20), rng.integers(2, 20, 20))
    labels = np.where(rng.random(base.size) < 0.2, rng.integers(0, C, base.size), base)
    probs = np.stack([rng.dirichlet(np.full(C, 0.4) + 3.0 * np.eye(C)[y]) for y in labels]).astype(np.float32)
    post, conf = _hmm_reference(probs, cfg)
    got = np.exp(np.asarray(_hmm_post(cfg, probs)))
    np.testing.assert_allclose(got, post, rtol=1e-4, atol=1e-6)
    np.testing.assert_array_equal(np.asarray(_decode(cfg, probs)), conf)
    assert len(set(conf.tolist())) > 2  # the stream did exercise confirmations


def test_hmm_long_sequence_near_zero_probabilities():
    rng = np.random.default_rng(5)
    C, T = 6, 5000
    labels = np.repeat(rng.integers(0, C, 50), T // 50)
    probs = np.stack([rng.dirichlet(np.full(C, 0.05) + 2.0 * np.eye(C)[y]) for y in labels])
    probs[rng.random(probs.shape) < 0.3] = 0.0  # exact zeros, denormals and tiny values
    probs[rng.random(probs.shape) < 0.1] = 1e-42
    probs[rng.random(probs.shape) < 0.1] = 1e-30
    probs = probs.astype(np.float32)
    for cfg in (D.HmmConfig(temperature=1.0, prob_floor=1e-6, switch_rate_per_s=0.2),
                D.HmmConfig(temperature=3.0, prob_floor=1e-6, switch_rate_per_s=0.01)):
        post, _ = _hmm_reference(probs, cfg)
        lp = np.asarray(_hmm_post(cfg, probs))
        assert np.isfinite(lp).all() and np.abs(np.exp(lp).sum(1) - 1).max() < 1e-5
        np.testing.assert_allclose(np.exp(lp), post, atol=1e-5)
        # the smallest posteriors too, in logs (float64 reference, no underflow with the floor)
        np.testing.assert_allclose(lp, np.log(post), atol=2e-3)
        assert lp.min() < -15  # the sequence did push some posteriors near zero (below float32 eps)


def _two_class(labels, top):
    return np.where(np.asarray(labels)[:, None] == np.arange(2), top, 1 - top).astype(np.float32)


def test_hmm_confirmation_timing_by_hand():
    # three classes from the uniform start, frames (0.9, 0.05, 0.05), q = 1 / 10 Hz = 0.1:
    # frame 0: P = 0.9 / (0.9 + 0.05 + 0.05) = 0.9 < 0.95, not confirmed;
    # frame 1: predicted 0.9 x 0.9 + 0.05 x 0.1 = 0.815 (the others 0.0925 each),
    #          P = 0.815 x 0.9 / (0.815 x 0.9 + 2 x 0.0925 x 0.05) = 0.98755 >= 0.95: confirmed
    cfg = D.HmmConfig(threshold=0.95, switch_rate_per_s=1.0, temperature=1.0, prob_floor=1e-3)
    probs = _confident(np.zeros(5, int), 3, top=0.9)
    post = np.exp(np.asarray(_hmm_post(cfg, probs)))
    np.testing.assert_allclose(post[:2, 0], [0.9, 0.7335 / (0.7335 + 0.00925)], rtol=1e-5)
    np.testing.assert_array_equal(np.asarray(_decode(cfg, probs)), [-1, 0, 0, 0, 0])

    # two classes, frames (0.9, 0.1), temperature 1 (r = 9 per frame), q = 0.05: the log odds of
    # class 1 follow L <- +-log r + log(((1 - q) e^L + q) / ((1 - q) + q e^L)); the plateau x = e^L*
    # solves q x^2 + (1 - q)(1 - r) x - r q = 0
    q, r, n0 = 0.05, 9.0, 60
    x = (-(1 - q) * (1 - r) + math.sqrt((1 - q) ** 2 * (1 - r) ** 2 + 4 * r * q * q)) / (2 * q)
    plateau = x / (1 + x)
    assert abs(plateau - 0.99347) < 1e-5
    L, odds = 0.0, []
    for t in range(n0 + 20):
        L = (1 if t >= n0 else -1) * math.log(r) + math.log(((1 - q) * math.exp(L) + q) / ((1 - q) + q * math.exp(L)))
        odds.append(L)
    odds = np.array(odds)
    logit = math.log(0.99 / 0.01)
    first0 = int(np.argmax(-odds[:n0] >= logit))
    k = int(np.argmax(odds[n0:] >= logit))
    assert k == 3  # the 4th frame of the new class, 0.3 s after the change
    cfg = D.HmmConfig(threshold=0.99, switch_rate_per_s=0.5, temperature=1.0, prob_floor=1e-3, refractory_s=0.0)
    probs = _two_class(np.r_[np.zeros(n0, int), np.ones(20, int)], 0.9)
    post = np.exp(np.asarray(_hmm_post(cfg, probs)))
    np.testing.assert_allclose(post[n0 - 1, 0], plateau, rtol=1e-5)
    np.testing.assert_allclose(np.log(post[:, 1] / post[:, 0]), odds, atol=1e-4)
    out = np.asarray(_decode(cfg, probs))
    assert (out[:first0] == -1).all() and (out[first0:n0 + k] == 0).all() and (out[n0 + k:] == 1).all()
    # a threshold above the plateau is never reached: nothing is ever confirmed
    high = D.HmmConfig(threshold=0.995, switch_rate_per_s=0.5, temperature=1.0, prob_floor=1e-3)
    assert (np.asarray(_decode(high, probs)) == -1).all()


def test_hmm_refractory_holds_a_flicker():
    # one very confident wrong frame at 30 is confirmed (P(1) = 0.96 >= 0.92); the way back to 0 is
    # held for the refractory time (1 s = 10 frames), so the flicker costs one command, not two
    # in quick succession; without it, class 0 is confirmed again two frames later. (The first
    # frame's posterior is exactly 0.9: a threshold of 0.9 would be a tie that float rounding
    # decides, differently on a GPU.)
    labels = np.zeros(50, int)
    probs = _confident(labels, 3, top=0.9)
    probs[30] = [0.0005, 0.999, 0.0005]
    for refractory_s, back in ((1.0, 40), (0.0, 32)):
        cfg = D.HmmConfig(threshold=0.92, switch_rate_per_s=0.5, temperature=1.0, prob_floor=1e-3,
                          refractory_s=refractory_s)
        out = np.asarray(_decode(cfg, probs))
        np.testing.assert_array_equal(out, _hmm_reference(probs, cfg)[1])
        assert out[29] == 0 and (out[30:back] == 1).all() and (out[back:] == 0).all()


def test_hmm_jit_vmap_decode_agree_with_step_loop():
    rng = np.random.default_rng(9)
    C, T, W = 4, 60, 3
    labels = np.repeat(rng.integers(0, C, (W, 6)), 10, axis=1)
    probs = np.stack([_probs_for_labels(l, C, rng) for l in labels])
    cfg = D.HmmConfig(threshold=0.95, switch_rate_per_s=0.5, temperature=0.7, prob_floor=1e-2)
    state, loop, step = D.init(cfg, C), [], jax.jit(D.step)
    for t in range(T):
        state, y = step(cfg, state, probs[0, t])
        loop.append(int(y))
    np.testing.assert_array_equal(np.asarray(_decode(cfg, probs[0])), loop)
    assert len(set(loop)) > 2
    batched = np.asarray(jax.jit(jax.vmap(D.decode, (None, 0)))(cfg, probs))
    for w in range(W):
        np.testing.assert_array_equal(batched[w], np.asarray(_decode(cfg, probs[w])))
    thr = [0.6, 0.95, 0.999]
    cfgs = D.HmmConfig(threshold=jnp.array(thr), switch_rate_per_s=jnp.full(3, 0.5), temperature=jnp.full(3, 0.7),
                       refractory_s=jnp.full(3, 0.5), prob_floor=jnp.full(3, 1e-2))
    out = np.asarray(jax.jit(jax.vmap(D.decode, (0, None)))(cfgs, probs[1]))
    for i, th in enumerate(thr):
        single = D.HmmConfig(threshold=th, switch_rate_per_s=0.5, temperature=0.7, prob_floor=1e-2)
        np.testing.assert_array_equal(out[i], np.asarray(_decode(single, probs[1])))
        np.testing.assert_array_equal(out[i], _hmm_reference(probs[1], single)[1])


def test_bad_configs():
    with pytest.raises(ConfigError, match="fraction"):
        D.VoteConfig(threshold=50)
    with pytest.raises(ConfigError, match="holds no frame"):
        D.VoteConfig(buffer_s=0.01)
    with pytest.raises(ConfigError, match="threshold_nats"):
        D.CusumConfig(threshold_nats=0.0)
    with pytest.raises(ConfigError, match="refractory_s"):
        D.CusumConfig(refractory_s=-1.0)
    with pytest.raises(ConfigError, match=">= 2 classes"):
        D.init(D.CusumConfig(), 1)
    with pytest.raises(ConfigError, match="unknown decoder"):
        D.init(object(), 3)
    with pytest.raises(ConfigError, match=r"\(C,\)"):
        D.step(D.CusumConfig(), D.init(D.CusumConfig(), 3), np.ones((2, 3)) / 3)
    assert D.CusumConfig(threshold_nats=5.0, evidence_clip_nats=2.5).frames_to_confirm() == math.ceil(5 / 2.5)
    for kw, match in (({"threshold": 1.0}, "threshold"), ({"threshold": 0.0}, "threshold"),
                      ({"switch_rate_per_s": 0.0}, "switch_rate_per_s"), ({"switch_rate_per_s": 6.0}, "sticky"),
                      ({"temperature": 0.0}, "temperature"), ({"refractory_s": -0.1}, "refractory_s"),
                      ({"prob_floor": 0.0}, "prob_floor"), ({"prob_floor": 0.2}, "prob_floor"),
                      ({"frame_rate_hz": 0.0}, "frame_rate_hz"), ({"class_prior": (1.0, 0.0, 1.0)}, "class_prior"),
                      ({"class_prior": (1.0,)}, "class_prior")):
        with pytest.raises(ConfigError, match=match):
            D.HmmConfig(**kw)
    with pytest.raises(ConfigError, match="class_prior holds 3"):
        D.init(D.HmmConfig(class_prior=(1, 1, 2)), 4)
    assert D.HmmConfig(class_prior=[1, 1, 2]).class_prior == (0.25, 0.25, 0.5)
    assert D.HmmConfig(switch_rate_per_s=5.0).switch_rate_per_s == 5.0  # exactly half a switch per frame is allowed
