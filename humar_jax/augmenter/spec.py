"""What the OpenCap v0.3 marker augmenter is, independent of how it runs: its version, its parts'
input keypoints, output markers and depth. Pure data (no JAX, no Flax), so the weight installer
and the network read it without importing one another. (The body model, a lower layer, never
imports the augmenter: it keeps its own marker list, which a test checks against
:data:`AUGMENTED_MARKERS`.)"""

from __future__ import annotations

MODEL_VERSION = "v0.3"
HIDDEN = 128

LOWER_FEATURES: tuple[str, ...] = (
    "Neck", "RShoulder", "LShoulder", "RHip", "LHip", "RKnee", "LKnee",
    "RAnkle", "LAnkle", "RHeel", "LHeel", "RSmallToe", "LSmallToe", "RBigToe", "LBigToe",
)  # fmt: skip
LOWER_RESPONSES: tuple[str, ...] = (
    "r.ASIS_study", "L.ASIS_study", "r.PSIS_study", "L.PSIS_study",
    "r_knee_study", "r_mknee_study", "r_ankle_study", "r_mankle_study",
    "r_toe_study", "r_5meta_study", "r_calc_study",
    "L_knee_study", "L_mknee_study", "L_ankle_study", "L_mankle_study",
    "L_toe_study", "L_calc_study", "L_5meta_study",
    "r_shoulder_study", "L_shoulder_study", "C7_study",
    "r_thigh1_study", "r_thigh2_study", "r_thigh3_study",
    "L_thigh1_study", "L_thigh2_study", "L_thigh3_study",
    "r_sh1_study", "r_sh2_study", "r_sh3_study", "L_sh1_study", "L_sh2_study", "L_sh3_study",
    "RHJC_study", "LHJC_study",
)  # fmt: skip
UPPER_FEATURES: tuple[str, ...] = ("Neck", "RShoulder", "LShoulder", "RElbow", "LElbow", "RWrist", "LWrist")
UPPER_RESPONSES: tuple[str, ...] = (
    "r_lelbow_study", "r_melbow_study", "r_lwrist_study", "r_mwrist_study",
    "L_lelbow_study", "L_melbow_study", "L_lwrist_study", "L_mwrist_study",
)  # fmt: skip
#: The 43 augmented markers, in output order (lower then upper), as in Pose2Sim's ``*_LSTM.trc``.
AUGMENTED_MARKERS: tuple[str, ...] = LOWER_RESPONSES + UPPER_RESPONSES
LOWER_LAYERS = 4
UPPER_LAYERS = 5

#: Per part: ``(feature keypoints, response markers, LSTM layers)``.
PART_SPECS: dict[str, tuple[tuple[str, ...], tuple[str, ...], int]] = {
    "lower": (LOWER_FEATURES, LOWER_RESPONSES, LOWER_LAYERS),
    "upper": (UPPER_FEATURES, UPPER_RESPONSES, UPPER_LAYERS),
}

#: The rate OpenCap's augmenter was trained at (Hz): the ``training_rate_hz`` of the installed
#: model, and of checkpoints that do not record one. stanfordnmbl/marker-enhancer, the training
#: code of these models ("The LSTM model is the default model used in OpenCap (v0.3)"):
#: ``train_lstm_linear.py`` "Default sampling frequency is 60Hz" (``default_sf = 60``), every
#: dataset resampled to it except one body-model dataset at 100 Hz (``settings.py``,
#: ``sampling_frequencies``), training sequences of ``num_frames = 60`` frames (1 s); its test
#: TRCs are 60 Hz. OpenCap itself runs the augmenter at the video's rate, 60 Hz unless a session
#: says otherwise (opencap-core ``utils.py``: "If not, set to 60"). See docs/augmenter.md.
TRAINING_RATE_HZ = 60.0
#: Accepted range, without ``allow_rate_mismatch``, of the factor between the rate the LSTM
#: effectively runs at (input rate x LSTM steps per frame) and :data:`TRAINING_RATE_HZ`. Asymmetric,
#: as measured on HUMAR-S (``experiments/augmenter_rate.py``, docs/augmenter.md "Input rate"): a
#: slower LSTM clock (motion looks faster than in training) raised the p95 marker error by 7 mm at
#: 0.5x and 41 mm at 1/6x, while 1.2-2x (motion looks slower) changed it by under 1 mm.
RATE_FACTOR_RANGE = (0.8, 2.0)
