"""Export a subject's body model as an OpenSim model (``.osim``), so our ``.mot`` plays in OpenSim.

``write_osim(path, model)`` writes an OpenSim 4 model file with the standard library only (no
OpenSim needed at run time): the same segments, joints, coordinate names, limits and markers as
:class:`~humar_jax.body.model.BodyModel`, so OpenSim's forward kinematics of the exported model
reproduces :func:`~humar_jax.body.fk.forward_kinematics` (markers to ~1e-15 m, ``tests/
test_osim_export.py``) and a ``.mot`` written by :func:`humar_jax.io.mot.write_mot` drives it as
written (column labels = coordinate names, degrees).

The mapping:

* **Ground**: OpenSim's Y-up ground *is* the frame of our root coordinates (``docs/conventions.
  md``); our Z-up world is ``C_WORLD_YUP @`` ground. Gravity ``-9.80665`` m/s^2 along ground Y.
* **Bodies** = the 12 segments (:data:`~humar_jax.body.topology.SEGMENT_NAMES`), body frame =
  our segment frame (origin the proximal joint centre, pelvis mid-ASIS; ``X`` anterior, ``Y``
  proximal, ``Z`` right). Mass and centre of mass from the model (de Leva 1996); inertia from de
  Leva's radii of gyration (Table 4, male) about the centre of mass, principal axes taken along the
  segment frame (an approximation; IK does not use inertia).
* **Joints**: ``ground_pelvis`` is a CustomJoint with ``rotation1..3`` about ground Z, X, Y
  (``pelvis_tilt``, ``pelvis_list``, ``pelvis_rotation``) and translations along ground X, Y, Z
  (``pelvis_tx/ty/tz``). Every other joint is a CustomJoint on a parent offset frame at
  ``joint_offset_m`` (orientation zero) whose ``rotation1, 2, 3`` are about Z, X, Y:
  OpenSim composes a CustomJoint's rotations as body-fixed (intrinsic) successive rotations, so
  ``R_parent_child = Rz(a) Rx(b) Ry(c)`` exactly as our FK (checked numerically against OpenSim in
  the tests). A slot that is ``-q`` in our topology gets the negated axis (a rotation of ``q``
  about ``-Z`` is ``Rz(-q)``), so every coordinate's value is our ``q`` in radians with our sign
  (flexion positive etc.); a subject-constant slot (static knee varus, carrying angle...) is a
  ``Constant`` function with no coordinate.
* **Coordinates**: ``ROOT_NAMES`` (unclamped; the default pose stands on the floor ``y = 0``) and
  ``DOF_NAMES`` with ``range = q_limits_rad``, ``clamped`` so OpenSim's IK honours our bounds.
* **Markers**: the 43 ``MARKER_NAMES`` on their segments at ``marker_local_m``.
* **Display**: one ellipsoid per body from its origin to its distal joint (no bone meshes; the GUI
  shows the ellipsoids, body frames and markers).
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np

from humar_jax.body import topology as topo
from humar_jax.body.dofs import DOF_NAMES, ROOT_NAMES
from humar_jax.safe_io import write_text

#: OpenSim document version written (OpenSim 4.0+ format, read by 4.x).
OSIM_DOCUMENT_VERSION = "40000"
GRAVITY_M_S2 = 9.80665
#: de Leva (1996) Table 4 (male) radii of gyration as fractions of the segment length, assigned to
#: (the antero-posterior X axis, the long Y axis, the medio-lateral Z axis) as (transverse,
#: longitudinal, sagittal) in the common reading of the table (its columns' axes are not spelled
#: out; the two transverse radii differ by <= 7 %). Pelvis and torso take the whole trunk's
#: (CERV-MIDH) percentages of their own lengths: a plausible stand-in, not a measurement.
RADII_OF_GYRATION = {
    "pelvis": (0.306, 0.169, 0.328),
    "torso": (0.306, 0.169, 0.328),  # the rigid head's mass is in the torso
    "humerus": (0.269, 0.158, 0.285),
    "forearm": (0.265, 0.121, 0.276),  # the rigid hand's mass is in the forearm
    "femur": (0.329, 0.149, 0.329),
    "tibia": (0.249, 0.103, 0.255),
    "foot": (0.124, 0.245, 0.257),  # the foot's long axis is X (heel-toe), not Y
}
_ROOT_RANGE = {"pelvis_tx": (-10.0, 10.0), "pelvis_ty": (-10.0, 10.0), "pelvis_tz": (-10.0, 10.0),
               "pelvis_tilt": (-np.pi, np.pi), "pelvis_list": (-np.pi, np.pi), "pelvis_rotation": (-np.pi, np.pi)}
_AXES = np.eye(3)[[2, 0, 1]]  # rotation1, 2, 3 about Z, X, Y


def _vec(v) -> str:
    return " ".join(repr(float(x)) for x in np.ravel(v))


def _sub(parent: ET.Element, tag: str, text: str | None = None, **attrib) -> ET.Element:
    e = ET.SubElement(parent, tag, attrib)
    if text is not None:
        e.text = text
    return e


def _coordinate(parent: ET.Element, name: str, lo: float, hi: float, clamped: bool, default: float = 0.0) -> None:
    c = _sub(parent, "Coordinate", name=name)
    _sub(c, "default_value", repr(float(default)))
    _sub(c, "default_speed_value", "0")
    _sub(c, "range", _vec([lo, hi]))
    _sub(c, "clamped", "true" if clamped else "false")
    _sub(c, "locked", "false")


def _transform_axis(st: ET.Element, name: str, axis, coordinate: str | None, constant: float = 0.0) -> None:
    ta = _sub(st, "TransformAxis", name=name)
    _sub(ta, "coordinates", coordinate or "")
    _sub(ta, "axis", _vec(axis))
    if coordinate is None:
        f = _sub(ta, "Constant", name="function")
        _sub(f, "value", repr(float(constant)))
    else:
        f = _sub(ta, "LinearFunction", name="function")
        _sub(f, "coefficients", "1 0")


def _offset_frame(parent: ET.Element, name: str, socket_parent: str, translation) -> None:
    f = _sub(parent, "PhysicalOffsetFrame", name=name)
    _sub(f, "socket_parent", socket_parent)
    _sub(f, "translation", _vec(translation))
    _sub(f, "orientation", "0 0 0")


def _distal_points_m(a: dict[str, np.ndarray]) -> np.ndarray:
    """``(S, 3)`` a point at each segment's far end, in its own frame (for inertia and display)."""
    off, mk, jl = a["joint_offset_m"], a["marker_local_m"], a["joint_local_m"]
    out = np.zeros((topo.NUM_SEGMENTS, 3))
    out[topo.SEG["pelvis"]] = 0.5 * (off[topo.SEG["femur_r"]] + off[topo.SEG["femur_l"]])
    out[topo.SEG["torso"]] = mk[topo.marker_index("C7_study")]
    for s in "rl":
        out[topo.SEG[f"humerus_{s}"]] = off[topo.SEG[f"forearm_{s}"]]
        out[topo.SEG[f"forearm_{s}"]] = jl[topo.JOINT_NAMES.index(f"wrist_{s}")]
        out[topo.SEG[f"femur_{s}"]] = off[topo.SEG[f"tibia_{s}"]]
        out[topo.SEG[f"tibia_{s}"]] = off[topo.SEG[f"foot_{s}"]]
        out[topo.SEG[f"foot_{s}"]] = mk[topo.marker_index(f"{'r' if s == 'r' else 'L'}_toe_study")]
    return out


def segment_inertia_kg_m2(a: dict[str, np.ndarray]) -> np.ndarray:
    """``(S, 3)`` principal moments ``(Ixx, Iyy, Izz)`` about each segment's centre of mass, along
    its frame axes: ``mass * (radius_of_gyration * length)^2`` (de Leva 1996 Table 4); the length
    is the origin-to-distal-point distance (pelvis: mid-ASIS to mid-HJC; foot: ankle to toe)."""
    length = np.linalg.norm(_distal_points_m(a), axis=1)
    k = np.array([RADII_OF_GYRATION[n.rsplit("_", 1)[0] if n[-2:] in ("_r", "_l") else n]
                  for n in topo.SEGMENT_NAMES])
    return a["segment_mass_kg"][:, None] * (k * length[:, None]) ** 2


def _body(bodyset: ET.Element, name: str, mass: float, com, inertia, distal) -> None:
    b = _sub(bodyset, "Body", name=name)
    _sub(b, "mass", repr(float(mass)))
    _sub(b, "mass_center", _vec(com))
    _sub(b, "inertia", _vec(list(inertia) + [0.0, 0.0, 0.0]))
    # display: an ellipsoid centred half-way to the distal point, long along the segment's axis
    half = 0.5 * np.asarray(distal)
    comps = _sub(b, "components")
    frame = _sub(comps, "PhysicalOffsetFrame", name=f"{name}_geometry_frame")
    _sub(frame, "socket_parent", "..")
    _sub(frame, "translation", _vec(half))
    _sub(frame, "orientation", "0 0 0")
    geoms = _sub(frame, "attached_geometry")
    length = float(np.linalg.norm(distal))
    radii = np.full(3, max(0.12 * length, 0.02))
    radii[int(np.argmax(np.abs(distal)))] = max(0.5 * length, 0.02)
    e = _sub(geoms, "Ellipsoid", name=f"{name}_geometry")
    _sub(e, "socket_frame", "..")
    _sub(e, "radii", _vec(radii))
    appearance = _sub(e, "Appearance")
    _sub(appearance, "opacity", "0.5")
    _sub(appearance, "color", "0.9 0.85 0.75")


def osim_xml(model, name: str = "humar_jax_22dof") -> str:
    """The OpenSim model (XML text) of ``model`` (a :class:`~humar_jax.body.model.BodyModel`)."""
    from humar_jax.body.fk import standing_root
    from humar_jax.body.model import to_numpy

    a = to_numpy(model)
    q_lim = a["q_limits_rad"]
    const = topo.SLOT_SIGN * a["joint_const_rad"]  # the angle of each constant slot
    inertia = segment_inertia_kg_m2(a)
    distal = _distal_points_m(a)

    doc = ET.Element("OpenSimDocument", Version=OSIM_DOCUMENT_VERSION)
    m = _sub(doc, "Model", name=name)
    _sub(m, "credits", "humar-jax 22-DoF ISB body model, exported by humar_jax.body.osim")
    _sub(m, "publications", "Wu et al. (2002, 2005) ISB joint coordinate systems; de Leva (1996) segment inertia")
    _sub(m, "length_units", "meters")
    _sub(m, "force_units", "N")
    _sub(m, "gravity", _vec([0.0, -GRAVITY_M_S2, 0.0]))
    _sub(m, "Ground", name="ground")

    bodyset = _sub(_sub(m, "BodySet", name="bodyset"), "objects")
    for s, seg in enumerate(topo.SEGMENT_NAMES):
        _body(bodyset, seg, a["segment_mass_kg"][s], a["segment_com_local_m"][s], inertia[s], distal[s])

    joints = _sub(_sub(m, "JointSet", name="jointset"), "objects")
    # ground -> pelvis: the six OpenSim pelvis coordinates, rotations body-fixed Z, X, Y
    j = _sub(joints, "CustomJoint", name="ground_pelvis")
    _sub(j, "socket_parent_frame", "/ground")
    _sub(j, "socket_child_frame", "/bodyset/pelvis")
    coords = _sub(j, "coordinates")
    standing = dict(zip(ROOT_NAMES, np.asarray(standing_root(model), np.float64)))  # feet on the floor
    for n in ROOT_NAMES[3:] + ROOT_NAMES[:3]:
        _coordinate(coords, n, *_ROOT_RANGE[n], clamped=False, default=standing[n])
    st = _sub(j, "SpatialTransform")
    for k in range(3):
        _transform_axis(st, f"rotation{k + 1}", _AXES[k], ROOT_NAMES[3 + k])
    for k in range(3):
        _transform_axis(st, f"translation{k + 1}", np.eye(3)[k], ROOT_NAMES[k])

    for s in range(1, topo.NUM_SEGMENTS):
        seg, parent = topo.SEGMENT_NAMES[s], topo.SEGMENT_NAMES[topo.SEGMENT_PARENTS[s]]
        j = _sub(joints, "CustomJoint", name=f"{parent}_{seg}")
        _sub(j, "socket_parent_frame", f"{parent}_offset")
        _sub(j, "socket_child_frame", f"/bodyset/{seg}")
        coords = _sub(j, "coordinates")
        for k in range(3):
            d = topo.SLOT_DOF[s, k]
            if d >= 0:
                _coordinate(coords, DOF_NAMES[d], q_lim[d, 0], q_lim[d, 1], clamped=True)
        frames = _sub(j, "frames")
        _offset_frame(frames, f"{parent}_offset", f"/bodyset/{parent}", a["joint_offset_m"][s])
        st = _sub(j, "SpatialTransform")
        for k in range(3):
            d = topo.SLOT_DOF[s, k]
            if d >= 0:
                _transform_axis(st, f"rotation{k + 1}", topo.SLOT_SIGN[s, k] * _AXES[k], DOF_NAMES[d])
            else:
                _transform_axis(st, f"rotation{k + 1}", _AXES[k], None, const[s, k])
        for k in range(3):
            _transform_axis(st, f"translation{k + 1}", np.eye(3)[k], None)

    markers = _sub(_sub(m, "MarkerSet", name="markerset"), "objects")
    for i, n in enumerate(topo.MARKER_NAMES):
        mk = _sub(markers, "Marker", name=n)
        _sub(mk, "socket_parent_frame", f"/bodyset/{topo.SEGMENT_NAMES[topo.MARKER_SEGMENT[i]]}")
        _sub(mk, "location", _vec(a["marker_local_m"][i]))
        _sub(mk, "fixed", "false")
    ET.indent(doc, space="\t")
    return '<?xml version="1.0" encoding="UTF-8" ?>\n' + ET.tostring(doc, encoding="unicode") + "\n"


def write_osim(path: str | Path, model, name: str | None = None) -> Path:
    """Write ``model`` as an OpenSim ``.osim`` at ``path`` (atomically); the model is named
    ``name`` (default: the file's stem)."""
    path = Path(path)
    return write_text(path, osim_xml(model, name or path.stem))


def opensim_ik_solver(osim_path: str | Path, trc_path: str | Path, marker_weights: dict[str, float],
                      accuracy: float = 1e-5):
    """``(model, state, solver, times)``: OpenSim's ``InverseKinematicsSolver`` on a model and a TRC
    with marker tasks ``marker_weights`` (name -> weight), no coordinate tasks, constraints enforced,
    not yet assembled; ``times`` are the TRC's frame times (needs the ``opensim`` package)."""
    import opensim as osim

    model = osim.Model(str(osim_path))
    state = model.initSystem()
    weights = osim.SetMarkerWeights()
    for n, w in marker_weights.items():
        weights.cloneAndAppend(osim.MarkerWeight(n, float(w)))
    solver = osim.InverseKinematicsSolver(model, osim.MarkersReference(str(trc_path), weights),
                                          osim.SimTKArrayCoordinateReference(), float("inf"))
    solver.setAccuracy(accuracy)
    times = [float(t) for t in osim.TimeSeriesTableVec3(str(trc_path)).getIndependentColumn()]
    return model, state, solver, times


def opensim_ik(osim_path: str | Path, trc_path: str | Path, marker_weights: dict[str, float],
               n_frames: int | None = None, accuracy: float = 1e-5) -> tuple[np.ndarray, np.ndarray]:
    """OpenSim's own IK of a TRC on a model (needs the ``opensim`` package; for comparisons only).

    ``InverseKinematicsSolver`` as the ``InverseKinematicsTool`` runs it: the first frame assembled
    from the model's default pose, the rest tracked from the previous frame; marker tasks with
    ``marker_weights`` (name -> weight), no coordinate tasks. OpenSim writes its log into the
    working directory: call it from a scratch folder (or after ``opensim.Logger.removeFileSink()``).

    Returns:
        ``(time_s (T,), x (T, 28))``: ``x = (ROOT_NAMES, DOF_NAMES)`` coordinates as OpenSim holds
        them (metres, radians), for a model exported by :func:`write_osim`.
    """
    model, state, solver, times = opensim_ik_solver(osim_path, trc_path, marker_weights, accuracy)
    times = times[:n_frames]
    coords = model.getCoordinateSet()
    names = ROOT_NAMES + DOF_NAMES
    out = []
    for i, t in enumerate(times):
        state.setTime(t)
        if i == 0:
            solver.assemble(state)
        else:
            solver.track(state)
        out.append([coords.get(n).getValue(state) for n in names])
    return np.asarray(times), np.asarray(out)
