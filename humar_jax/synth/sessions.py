"""Subjects, cue schedules and the per-trial action timelines of HUMAR-S.

A trial follows the paper's protocol: action cues at random 5-15 s intervals, each answered after a
reaction delay (< 1 s); a cue asks either for a lower-body posture (standing, walking, sitting,
squatting) or an upper-body action (labels 8-17). The lower-body grammar inserts the transitory
motions: ``sitting down`` before sitting, ``squatting down`` before squatting, ``standing up`` when
leaving either (a squat therefore ends "squatting -> standing up -> standing/walking"); a walk that
must end in a seat first decelerates. Labels change at motion onset (cue + reaction delay).

Balance: the cue kinds of the whole dataset are dealt from one shuffled deck holding every
upper-body label (8-17) and every lower-body command (1-4) equally often, so each of the 14 cued
labels is encountered equally often (+-1) across subjects. The grammar makes ``standing up`` as
frequent as ``sitting down`` + ``squatting down`` together (every seat or squat is left once).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from humar_jax.synth import actions as A
from humar_jax.errors import ConfigError


#: Bounds of a dataset's size (the paper: 11 subjects x 10 trials x 180 s at 10 Hz = 198,000 frames).
MAX_SUBJECTS, MAX_TRIALS, MAX_DURATION_S, MAX_TOTAL_FRAMES = 1000, 1000, 3600.0, 20_000_000


@dataclass(frozen=True)
class SessionConfig:
    """Protocol of one dataset. Times in seconds."""

    num_subjects: int = 11
    trials_per_subject: int = 10
    trial_duration_s: float = 180.0
    rate_hz: float = 10.0
    cue_interval_s: tuple[float, float] = (5.0, 15.0)
    first_cue_s: tuple[float, float] = (2.0, 4.0)
    reaction_delay_s: tuple[float, float] = (0.25, 0.9)
    num_women: int | None = None  # None: round(3/11 * subjects), the paper's 3 women / 8 men
    height_m: tuple[float, float] = (1.72, 0.09)  # cohort mean, sd (paper)
    mass_kg: tuple[float, float] = (70.21, 15.88)
    chair_height_m: tuple[float, float] = (0.42, 0.48)

    def validate(self) -> None:
        from humar_jax.validate import check_count, check_range, check_rate_hz

        check_count("--subjects", self.num_subjects, 1, MAX_SUBJECTS, "the paper has 11")
        check_count("--trials", self.trials_per_subject, 1, MAX_TRIALS, "the paper has 10 per subject")
        check_rate_hz("--rate-hz", self.rate_hz, 1.0, 120.0, "the paper uses 10-60 Hz")
        check_range("--duration-s", self.trial_duration_s, 0.0, MAX_DURATION_S, "the paper's trials last 180 s")
        frames = self.num_subjects * self.trials_per_subject * self.trial_duration_s * self.rate_hz
        if frames > MAX_TOTAL_FRAMES:
            raise ConfigError(f"--subjects x --trials x --duration-s x --rate-hz asks for {frames:.3g} frames, more "
                              f"than the {MAX_TOTAL_FRAMES:.0e} allowed (the paper's dataset has 1.98e+05); "
                              "generate fewer or shorter trials")
        lo, hi = self.cue_interval_s
        if not 0.5 <= lo <= hi:
            raise ConfigError(f"cue interval must satisfy 0.5 <= min <= max s (got {self.cue_interval_s})")
        if float(self.trial_duration_s) < self.first_cue_s[1] + lo + 2.0:
            raise ConfigError(
                f"--duration-s {self.trial_duration_s} is too short for one cue; use >= {self.first_cue_s[1] + lo + 2.0}"
            )


def default_config() -> SessionConfig:
    return SessionConfig()


@dataclass(frozen=True)
class Subject:
    """One synthetic participant and their movement style (dimensionless factors around 1)."""

    index: int
    sex: str
    height_m: float
    mass_kg: float
    amplitude: float  # gesture / posture amplitude
    tempo: float  # > 1: faster gestures and transitions
    asymmetry: float  # left-arm amplitude = amplitude * (1 - asymmetry), right * (1 + asymmetry)
    reaction_s: float  # mean reaction delay
    gait_amplitude: float
    arm_swing: float


def _standardise(x: np.ndarray, mean: float, sd: float) -> np.ndarray:
    if x.size < 3 or np.std(x) < 1e-9:
        return x
    return mean + sd * (x - x.mean()) / x.std()


def sample_subjects(config: SessionConfig, seed: int) -> list[Subject]:
    """The cohort: heights by sex, then affinely matched to the paper's mean +- sd (>= 3 subjects)."""
    config.validate()
    n = int(config.num_subjects)
    rng = np.random.default_rng(np.random.SeedSequence([int(seed), 7001]))
    n_women = int(round(3 * n / 11)) if config.num_women is None else int(config.num_women)
    sex = np.array(["F"] * n_women + ["M"] * (n - n_women))
    rng.shuffle(sex)
    h = np.where(sex == "F", rng.normal(1.64, 0.06, n), rng.normal(1.76, 0.065, n))
    h = np.clip(_standardise(h, *config.height_m), 1.45, 2.05)
    bmi = rng.normal(23.5, 3.5, n)
    m = bmi * h**2
    m = np.clip(_standardise(m, *config.mass_kg), 42.0, 130.0)
    subjects = []
    for i in range(n):
        subjects.append(
            Subject(
                index=i,
                sex=str(sex[i]),
                height_m=float(h[i]),
                mass_kg=float(m[i]),
                amplitude=float(np.clip(rng.normal(1.0, 0.08), 0.8, 1.2)),
                tempo=float(np.clip(rng.normal(1.0, 0.1), 0.75, 1.3)),
                asymmetry=float(rng.uniform(-0.08, 0.08)),
                reaction_s=float(rng.uniform(*config.reaction_delay_s)),
                gait_amplitude=float(np.clip(rng.normal(0.75, 0.06), 0.6, 0.9)),
                arm_swing=float(np.clip(rng.normal(1.0, 0.25), 0.4, 1.6)),
            )
        )
    return subjects


def cues_per_trial(config: SessionConfig) -> int:
    """Cues that fit a trial: first cue, then mean-interval spacing, keeping >= 1 interval at the end."""
    lo, hi = config.cue_interval_s
    usable = float(config.trial_duration_s) - float(np.mean(config.first_cue_s)) - 0.5 * (lo + hi)
    return max(1, int(usable // (0.5 * (lo + hi))) + 1)


def deal_cue_kinds(config: SessionConfig, seed: int) -> np.ndarray:
    """``(subjects, trials, N)`` cue labels for the whole dataset, from one balanced shuffled deck.

    Deck: every label in ``LOWER_COMMANDS + UPPER_LABELS`` (14 kinds) equally often. Within a trial
    the order is repaired so a cue never asks for what is already being done (no no-op cues).
    """
    config.validate()
    S, R, N = int(config.num_subjects), int(config.trials_per_subject), cues_per_trial(config)
    kinds = np.array(A.LOWER_COMMANDS + A.UPPER_LABELS)
    total = S * R * N
    rng = np.random.default_rng(np.random.SeedSequence([int(seed), 7002]))
    deck = np.concatenate([rng.permutation(kinds) for _ in range(-(-total // kinds.size))])[:total]
    deck = deck.reshape(S, R, N)
    for s in range(S):
        for r in range(R):
            deck[s, r] = _repair_order(deck[s, r], rng)
    return deck


def _repair_order(cues: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """Reorder (not replace) cues so no cue repeats the current lower posture / upper action."""
    for _ in range(200):
        lower, upper, ok = A.STANDING, A.IDLE, True
        for c in cues:
            if c in A.LOWER_COMMANDS:
                ok &= c != lower
                lower = c
            else:
                ok &= c != upper
                upper = c
        if ok:
            return cues
        cues = rng.permutation(cues)
    return cues  # pathological tiny trials: a repeated cue simply continues the current action


@dataclass(frozen=True)
class Segment:
    """One labelled piece of a stream: ``kind`` is a label id; ``variant`` a background variant or -1."""

    kind: int
    onset_s: float
    duration_s: float  # transition (min-jerk) duration into this segment
    variant: int = -1


@dataclass(frozen=True)
class TrialPlan:
    subject: Subject
    trial: int
    cue_times_s: np.ndarray  # (N,)
    cue_kinds: np.ndarray  # (N,)
    lower: tuple[Segment, ...]
    upper: tuple[Segment, ...]
    chair_height_m: float
    facing_rad: float  # standing heading while not walking (0 = facing the rig)


def _cue_times(config: SessionConfig, n: int, rng: np.random.Generator) -> np.ndarray:
    lo, hi = config.cue_interval_s
    latest = float(config.trial_duration_s) - lo  # the last action lasts >= one short interval
    best = None
    for _ in range(500):
        t = rng.uniform(*config.first_cue_s) + np.concatenate([[0.0], np.cumsum(rng.uniform(lo, hi, n - 1))])
        if t[-1] <= latest:
            return t
        best = t if best is None or t[-1] < best[-1] else best
    return best[best <= latest] if np.any(best <= latest) else best[:1]


def plan_trial(config: SessionConfig, subject: Subject, trial: int, cue_kinds: np.ndarray, seed: int) -> TrialPlan:
    """Cue times, reaction delays and the lower/upper segment timelines of one trial."""
    rng = np.random.default_rng(np.random.SeedSequence([int(seed), 7003, subject.index, int(trial)]))
    times = _cue_times(config, len(cue_kinds), rng)
    kinds = np.asarray(cue_kinds)[: len(times)]
    tempo = subject.tempo * rng.normal(1.0, 0.04)
    chair = float(rng.uniform(*config.chair_height_m))

    def dur(lo, hi):
        return float(rng.uniform(lo, hi) / tempo)

    lower = [Segment(A.STANDING, 0.0, 0.0)]
    upper = [Segment(A.IDLE, 0.0, 0.0)]
    state = A.STANDING
    for t_cue, k in zip(times, kinds):
        onset = float(t_cue + np.clip(rng.normal(subject.reaction_s, 0.12), 0.15, 0.95))
        if k in A.UPPER_LABELS:
            variant = int(rng.integers(len(A.BACKGROUND_VARIANTS))) if k == A.BACKGROUND else -1
            upper.append(Segment(int(k), onset, dur(0.5, 1.0), variant))
            continue
        state = _go_to(lower, state, int(k), onset, dur)
    facing = float(np.deg2rad(rng.uniform(-25.0, 25.0)))
    return TrialPlan(subject, int(trial), times, kinds, tuple(lower), tuple(upper), chair, facing)


def _go_to(lower: list, state: int, k: int, onset: float, dur) -> int:
    """Append to ``lower`` the segments that take the lower body from posture ``state`` to the cued
    posture ``k`` (``LOWER_COMMANDS``) from ``onset`` on, with the grammar's transitory motions
    (module docstring); ``dur(lo, hi)`` draws a transition duration. Returns the new posture."""
    if k == state:
        return state
    t = onset
    if state in (A.SITTING, A.SQUATTING):  # leave the seat / squat first
        d = dur(1.4, 2.2)
        lower.append(Segment(A.STANDING_UP, t, d))
        t += d
        state = A.STANDING
        if k == A.STANDING:
            lower.append(Segment(A.STANDING, t, 0.3))
            return state
    elif state == A.WALKING and k in (A.SITTING, A.SQUATTING):  # stop walking, then go down
        d = dur(0.8, 1.2)
        lower.append(Segment(A.STANDING, t, d, variant=1))  # variant 1: deceleration, labelled walking
        t += d
    if k == A.WALKING:
        lower.append(Segment(A.WALKING, t, dur(0.7, 1.0)))
    elif k == A.STANDING:
        lower.append(Segment(A.STANDING, t, dur(0.8, 1.2)))
    elif k == A.SITTING:
        d = dur(1.5, 2.4)
        lower.append(Segment(A.SITTING_DOWN, t, d))
        lower.append(Segment(A.SITTING, t + d, 0.0))
    elif k == A.SQUATTING:
        d = dur(1.3, 2.1)
        lower.append(Segment(A.SQUATTING_DOWN, t, d))
        lower.append(Segment(A.SQUATTING, t + d, 0.0))
    return int(k)


#: A lower-body cue naming a transitory motion asks for the posture it leads to.
_CUED_POSTURE = {A.SITTING_DOWN: A.SITTING, A.SQUATTING_DOWN: A.SQUATTING, A.STANDING_UP: A.STANDING}


def _label_id(label, allowed: tuple[int, ...], group: str) -> int:
    k = A.LABEL_NAMES.index(label) + 1 if isinstance(label, str) and label in A.LABEL_NAMES else label
    if isinstance(k, str) or int(k) not in allowed:
        names = ", ".join(A.LABEL_NAMES[i - 1] for i in allowed)
        raise ConfigError(f"scripted cue: {label!r} is not a {group}-body label ({names})")
    return int(k)


def scripted_plan(subject: Subject, cues, seed: int, trial: int = 0,
                  chair_height_m: tuple[float, float] = (0.42, 0.48)) -> TrialPlan:
    """The plan of a scripted session: ``cues`` is a sequence of ``(lower, upper, duration_s)``, each
    label a name of ``LABEL_NAMES`` or a label id; cue ``i`` starts at the sum of the earlier cues'
    durations (the first at 0 s). The subject answers each cue that changes something after their
    reaction delay, as in :func:`plan_trial`: the lower body goes to the cued posture through the
    grammar's transitory motions (a cued transitory label asks for the posture it leads to:
    ``"sitting down"`` -> sitting, the transition itself labelled ``sitting down``; leaving a seat
    inserts ``standing up``), the upper body blends into the cued action; both streams are
    independent, so any upper-body action can be performed seated. ``cue_kinds`` holds per cue the
    posture asked for when the lower body changes, else the upper-body label. Seeded by ``seed``,
    ``subject.index`` and ``trial`` (chair height, reaction delays, transition durations, facing)."""
    if len(cues) == 0:
        raise ConfigError("scripted_plan needs at least one cue")
    rng = np.random.default_rng(np.random.SeedSequence([int(seed), 7004, subject.index, int(trial)]))
    tempo = subject.tempo * rng.normal(1.0, 0.04)
    chair = float(rng.uniform(*chair_height_m))

    def dur(lo, hi):
        return float(rng.uniform(lo, hi) / tempo)

    lower = [Segment(A.STANDING, 0.0, 0.0)]
    upper = [Segment(A.IDLE, 0.0, 0.0)]
    state, action, t_cue = A.STANDING, A.IDLE, 0.0
    times, kinds = [], []
    for lo_label, up_label, duration_s in cues:
        if not float(duration_s) > 0:
            raise ConfigError(f"scripted cue {lo_label!r}/{up_label!r}: duration must be > 0 s, got {duration_s}")
        k_lo = _label_id(lo_label, A.LOWER_LABELS, "lower")
        k_lo = _CUED_POSTURE.get(k_lo, k_lo)
        k_up = _label_id(up_label, A.UPPER_LABELS, "upper")
        if k_up == A.BACKGROUND:
            raise ConfigError("scripted cue: 'background' needs a variant; script a concrete upper-body action")
        times.append(t_cue)
        kinds.append(k_lo if k_lo != state else k_up)
        if k_lo != state or k_up != action:
            onset = float(t_cue + np.clip(rng.normal(subject.reaction_s, 0.12), 0.15, 0.95))
            if k_up != action:
                upper.append(Segment(k_up, onset, dur(0.5, 1.0)))
                action = k_up
            state = _go_to(lower, state, k_lo, onset, dur)
        t_cue += float(duration_s)
    facing = float(np.deg2rad(rng.uniform(-25.0, 25.0)))
    return TrialPlan(subject, int(trial), np.asarray(times, np.float64), np.asarray(kinds, np.int64), tuple(lower),
                     tuple(upper), chair, facing)


def label_stream(segments: tuple[Segment, ...], time_s: np.ndarray) -> np.ndarray:
    """``(T,)`` per-frame label of a stream: the kind of the latest segment whose onset <= t.

    A deceleration segment (STANDING with ``variant == 1``) keeps the walking label.
    """
    onsets = np.array([s.onset_s for s in segments])
    labels = np.array([A.WALKING if (s.kind == A.STANDING and s.variant == 1) else s.kind for s in segments])
    idx = np.searchsorted(onsets, time_s, side="right") - 1
    return labels[np.clip(idx, 0, len(segments) - 1)].astype(np.int8)


def variant_stream(segments: tuple[Segment, ...], time_s: np.ndarray) -> np.ndarray:
    """``(T,)`` background-variant index per frame (-1 outside label 17)."""
    onsets = np.array([s.onset_s for s in segments])
    var = np.array([s.variant if s.kind == A.BACKGROUND else -1 for s in segments])
    idx = np.searchsorted(onsets, time_s, side="right") - 1
    return var[np.clip(idx, 0, len(segments) - 1)].astype(np.int8)
