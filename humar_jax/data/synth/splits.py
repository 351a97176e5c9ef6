"""Train / validation / test splits of HUMAR-S (keys are 1-based ``(subject, trial)`` pairs).

* :func:`sequence_split` is the paper's: for every subject, trial 10 is the test sequence and
  trials 1-9 train and validate (by default trials 8-9 validate: 70 / 20 / 10 %).
* :func:`subject_split` is subject-exclusive: whole subjects are held out.
"""

from __future__ import annotations

from humar_jax.errors import ConfigError

Key = tuple[int, int]


def sequence_split(keys: list[Key], test_trials=(10,), val_trials=(8, 9)) -> dict[str, list[Key]]:
    test, val = set(int(t) for t in test_trials), set(int(t) for t in val_trials)
    if test & val:
        raise ConfigError(f"test trials {sorted(test)} and validation trials {sorted(val)} overlap")
    out = {"train": [], "val": [], "test": []}
    for s, t in keys:
        out["test" if t in test else "val" if t in val else "train"].append((s, t))
    if not out["test"]:
        raise ConfigError(f"no trial numbered {sorted(test)} in the dataset (it has trials {sorted({t for _, t in keys})})")
    return out


def subject_split(keys: list[Key], test_subjects=(10, 11), val_subjects=(9,)) -> dict[str, list[Key]]:
    test, val = set(int(s) for s in test_subjects), set(int(s) for s in val_subjects)
    if test & val:
        raise ConfigError(f"test subjects {sorted(test)} and validation subjects {sorted(val)} overlap")
    out = {"train": [], "val": [], "test": []}
    for s, t in keys:
        out["test" if s in test else "val" if s in val else "train"].append((s, t))
    if not out["test"]:
        raise ConfigError(f"no subject numbered {sorted(test)} in the dataset")
    return out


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
