"""Matplotlib 3D rendering of the body model: skeleton, markers, keypoints and segment frames."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from humar_jax.body import topology as topo

#: (elevation, azimuth) in degrees. The neutral subject faces world +Y with their right towards +X,
#: so "front" looks from +Y, "side" from the subject's right (+X), "iso" from front-right.
VIEWS = {"iso": (15.0, 50.0), "front": (5.0, 90.0), "side": (5.0, 0.0), "back": (5.0, -90.0), "top": (89.0, 90.0)}

_SIDE_COLOUR = {1: "tab:red", -1: "tab:blue", 0: "0.25"}


def _side_of(name: str) -> int:
    if name[-2:] == "_r":
        return 1
    if name[-2:] == "_l":
        return -1
    return 0


def plot_fk(
    res,
    out_path: str | Path,
    *,
    view: str = "iso",
    title: str = "",
    observed_markers_m: np.ndarray | None = None,
    axis_length_m: float = 0.09,
    show_labels: bool = False,
    dpi: int = 130,
) -> Path:
    """Render one FK result to a PNG.

    Args:
        res: a :class:`~humar_jax.body.fk.FKResult` (unbatched).
        out_path: PNG path (parent folders are created).
        view: one of ``VIEWS`` (``iso``, ``front``, ``side``, ``back``, ``top``).
        title: figure title.
        observed_markers_m: optional ``(43, 3)`` measured markers drawn as hollow circles with a
            line to the model's marker (e.g. a static trial next to its calibrated model).
        axis_length_m: length of the segment-frame triads (X red, Y green, Z blue).
        show_labels: annotate markers with their names.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.lines import Line2D

    if view not in VIEWS:
        raise ValueError(f"unknown view {view!r}; choose one of {', '.join(VIEWS)}")
    J = np.asarray(res.joint_centres_world_m, dtype=np.float64)
    Mk = np.asarray(res.markers_world_m, dtype=np.float64)
    Kp = np.asarray(res.keypoints_world_m, dtype=np.float64)
    R = np.asarray(res.R_world_segment, dtype=np.float64)
    P = np.asarray(res.p_world_segment_m, dtype=np.float64)

    fig = plt.figure(figsize=(7.5, 8.5))
    ax = fig.add_subplot(projection="3d")
    jn = topo.JOINT_NAMES
    neck = Kp[topo.KEYPOINT_NAMES.index("Neck")]
    head = Kp[topo.KEYPOINT_NAMES.index("Head")]
    for a, b in topo.BONES:
        if "lumbar" in (a, b) and ("shoulder_r" in (a, b) or "shoulder_l" in (a, b)):
            continue  # the spine is drawn lumbar -> neck below
        i, j = jn.index(a), jn.index(b)
        side = _side_of(a) if _side_of(a) == _side_of(b) else 0
        ax.plot(*np.stack([J[i], J[j]]).T, color=_SIDE_COLOUR[side], lw=3.0, alpha=0.8)
    lumbar = J[jn.index("lumbar")]
    ax.plot(*np.stack([lumbar, neck, head]).T, color="0.25", lw=3.0, alpha=0.8)
    # Foot polygons: ankle -> heel -> small toe -> big toe -> ankle.
    for S in ("R", "L"):
        idx = [topo.KEYPOINT_NAMES.index(f"{S}{n}") for n in ("Ankle", "Heel", "SmallToe", "BigToe", "Ankle")]
        ax.plot(*Kp[idx].T, color=_SIDE_COLOUR[1 if S == "R" else -1], lw=1.5, alpha=0.7)
    # Segment frames.
    for s in range(topo.NUM_SEGMENTS):
        for k, c in enumerate(("r", "g", "b")):
            tip = P[s] + axis_length_m * R[s][:, k]
            ax.plot(*np.stack([P[s], tip]).T, color=c, lw=1.6)
    ax.scatter(*J.T, s=22, c="k", depthshade=False)
    m_side = np.array([topo.SEGMENT_SIDE[s] for s in topo.MARKER_SEGMENT])
    for side in (1, -1, 0):
        sel = m_side == side
        ax.scatter(*Mk[sel].T, s=14, c=_SIDE_COLOUR[side], marker="o", depthshade=False, edgecolors="w", linewidths=0.4)
    ax.scatter(*Kp.T, s=26, c="tab:orange", marker="^", depthshade=False, edgecolors="k", linewidths=0.3)
    if observed_markers_m is not None:
        obs = np.asarray(observed_markers_m, dtype=np.float64)
        ok = np.all(np.isfinite(obs), axis=-1)
        ax.scatter(*obs[ok].T, s=40, facecolors="none", edgecolors="tab:green", depthshade=False)
        for i in np.nonzero(ok)[0]:
            ax.plot(*np.stack([obs[i], Mk[i]]).T, color="tab:green", lw=0.6)
    if show_labels:
        for n, p in zip(topo.MARKER_NAMES, Mk):
            ax.text(*p, n.replace("_study", ""), fontsize=5)
    pts = np.concatenate([J, Mk, Kp])
    centre = 0.5 * (pts.min(0) + pts.max(0))
    half = 0.5 * float(np.max(pts.max(0) - pts.min(0))) + 0.05
    ax.set_xlim(centre[0] - half, centre[0] + half)
    ax.set_ylim(centre[1] - half, centre[1] + half)
    ax.set_zlim(centre[2] - half, centre[2] + half)
    ax.set_box_aspect((1, 1, 1))
    ax.set_xlabel("world X [m]")
    ax.set_ylabel("world Y [m]")
    ax.set_zlabel("world Z [m]")
    ax.view_init(*VIEWS[view])
    legend = [
        Line2D([], [], color="tab:red", lw=3, label="right side"),
        Line2D([], [], color="tab:blue", lw=3, label="left side"),
        Line2D([], [], ls="", marker="o", color="0.4", label="_study markers (43)"),
        Line2D([], [], ls="", marker="^", color="tab:orange", label="HALPE26 keypoints"),
        Line2D([], [], color="r", label="segment X (anterior)"),
        Line2D([], [], color="g", label="segment Y (proximal)"),
        Line2D([], [], color="b", label="segment Z (right)"),
    ]
    if observed_markers_m is not None:
        legend.append(Line2D([], [], ls="", marker="o", mfc="none", color="tab:green", label="measured markers"))
    ax.legend(handles=legend, loc="upper left", fontsize=7, framealpha=0.8)
    if title:
        import textwrap

        ax.set_title("\n".join(textwrap.fill(t, 90) for t in title.split("\n")), fontsize=9)
    fig.tight_layout()
    out = Path(out_path)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=dpi)
    plt.close(fig)
    return out
