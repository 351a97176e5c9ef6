"""Train / validation / test splits of HUMAR-S (keys are 1-based ``(subject, trial)`` pairs).

* :func:`sequence_split` is the paper's: for every subject, trial 10 is the test sequence and
  trials 1-9 train and validate (by default trials 8-9 validate: 70 / 20 / 10 %).
* :func:`subject_split` is subject-exclusive: whole subjects are held out.
"""

from __future__ import annotations

from humar_jax.errors import ConfigError

Key = tuple[int, int]


def _split(keys: list[Key], axis: int, what: str, test, val) -> dict[str, list[Key]]:
    """Split ``keys`` on their subject (``axis`` 0) or trial (1) number."""
    test, val = set(int(x) for x in test), set(int(x) for x in val)
    if test & val:
        raise ConfigError(f"test {what}s {sorted(test)} and validation {what}s {sorted(val)} overlap")
    out = {"train": [], "val": [], "test": []}
    for key in keys:
        out["test" if key[axis] in test else "val" if key[axis] in val else "train"].append(tuple(key))
    if not out["test"]:
        have = sorted({k[axis] for k in keys})
        raise ConfigError(f"no {what} numbered {sorted(test)} in the dataset (it has {what}s {have})")
    return out


def sequence_split(keys: list[Key], test_trials=(10,), val_trials=(8, 9)) -> dict[str, list[Key]]:
    """The paper's sequence-wise split: per subject, ``test_trials`` test, ``val_trials`` validate."""
    return _split(keys, 1, "trial", test_trials, val_trials)


def subject_split(keys: list[Key], test_subjects=(10, 11), val_subjects=(9,)) -> dict[str, list[Key]]:
    """Subject-exclusive: ``test_subjects`` test, ``val_subjects`` validate, the others train."""
    return _split(keys, 0, "subject", test_subjects, val_subjects)


def subject_folds(keys: list[Key], k: int) -> list[dict[str, list[Key]]]:
    """``k`` subject-exclusive folds (each subject tested exactly once; no validation set)."""
    subjects = sorted({s for s, _ in keys})
    if not 2 <= k <= len(subjects):
        raise ConfigError(f"k must be in [2, {len(subjects)}] for {len(subjects)} subjects (got {k})")
    folds = []
    for i in range(k):
        held = set(subjects[i::k])
        folds.append({"train": [x for x in keys if x[0] not in held], "val": [], "test": [x for x in keys if x[0] in held]})
    return folds
