"""The demo's scene: one subject of the paper's mean anthropometry performs the scripted square
protocol in front of the paper's stereo rig, rendered by the HUMAR-S generator
(:func:`humar_jax.synth.sessions.scripted_plan` -> :func:`humar_jax.synth.render.render_plan`):
ground-truth angles, keypoints and markers, and the two cameras' noisy 2D keypoints."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from humar_jax.demo.config import DemoConfig, Script


@dataclass(frozen=True)
class Session:
    """``subject`` (:class:`humar_jax.synth.sessions.Subject`), ``plan`` (its
    :class:`~humar_jax.synth.sessions.TrialPlan`), ``trial`` (the rendered arrays, ``docs/dataset.md``),
    ``rig`` (the :class:`~humar_jax.camera.model.CameraRig` it was rendered with), ``script``."""

    subject: object
    plan: object
    trial: dict
    rig: object
    script: Script

    @property
    def time_s(self) -> np.ndarray:
        return self.trial["time_s"]

    def cue_onsets_s(self) -> np.ndarray:
        """``(n_cues + 1,)`` cue onsets, the last = the session's end."""
        return np.r_[0.0, np.cumsum([c.duration_s for c in self.script.cues])]


def synthesise(config: DemoConfig, script: Script) -> Session:
    from humar_jax.synth import render, rigs, sessions

    sc = sessions.SessionConfig(num_subjects=1, trials_per_subject=1, trial_duration_s=script.duration_s,
                                rate_hz=config.rate_hz, height_m=(1.72, 0.0), mass_kg=(70.0, 0.0))
    # the paper's mean participant (1.72 m, 70 kg), with a sampled movement style and reaction time
    subject = dataclasses.replace(sessions.sample_subjects(sc, config.seed)[0], height_m=1.72, mass_kg=70.0)
    plan = sessions.scripted_plan(subject, [(c.lower, c.upper, c.duration_s) for c in script.cues], config.seed)
    render_config = render.default_config()
    trial = render.render_plan(sc, render_config, plan, config.seed)
    return Session(subject, plan, trial, rigs.static_rig(render_config.rig), script)
