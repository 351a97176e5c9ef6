"""Bad input through ``humar_jax.cli.main``: exit 2, exactly one ``error:`` line and no traceback on
stderr, no output written, every input byte-for-byte unchanged. One case per class of the
hardening issue (tracebacks, silent garbage, clobbering, unbounded work, misleading messages),
(the atomic writers and Ctrl-C: ``test_safe_io.py``). Small inputs, nothing is computed before the refusal unless the
case needs it (a threshold nothing passes)."""

from __future__ import annotations

import hashlib
import json
import os
from pathlib import Path

import numpy as np
import pytest

from humar_jax.cli import main
from humar_jax.errors import ConfigError, InputFileError
from humar_jax import safe_io as safe
from humar_jax.io.trc import write_trc

NAMES = ["Head", "Neck", "RShoulder", "LShoulder", "RHip", "LHip", "RAnkle", "LAnkle"]
HEIGHTS_M = [1.7, 1.5, 1.45, 1.45, 0.95, 0.95, 0.08, 0.08]


def _person(frames: int = 10) -> np.ndarray:
    """``(frames, 8, 3)`` a standing person in the world frame (Z up), metres."""
    x = np.array([0.0, 0.0, 0.2, -0.2, 0.1, -0.1, 0.1, -0.1])
    p = np.stack([x, np.zeros(8), np.array(HEIGHTS_M)], axis=-1)
    return np.repeat(p[None], frames, axis=0) + 0.01 * np.arange(frames)[:, None, None]


def _digest(paths) -> dict[str, str]:
    out = {}
    for p in paths:
        p = Path(p)
        for f in sorted(p.rglob("*")) if p.is_dir() else [p]:
            if f.is_file():
                out[str(f)] = hashlib.sha256(f.read_bytes()).hexdigest()
    return out


def refused(capsys, argv, inputs=(), outputs=(), expect="") -> str:
    """Run ``humar ARGV``; assert the refusal contract and return the error line."""
    before_in, before_out = _digest(inputs), _digest(outputs)
    try:
        rc = main([str(a) for a in argv])
    except SystemExit as exc:  # argparse's own refusals (a malformed number) exit from parse_args
        rc = exc.code
    err = capsys.readouterr().err
    assert rc == 2, err
    assert "Traceback" not in err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: "), err
    assert expect in lines[0], lines[0]
    assert _digest(inputs) == before_in, "an input changed"
    for o in outputs:  # absent, or exactly as before
        assert _digest([o]) == {k: v for k, v in before_out.items() if k.startswith(str(o))}, f"{o} changed"
    return lines[0]


def _trc(path: Path, p=None, rate=30.0, up="y") -> Path:
    return write_trc(path, NAMES, _person() if p is None else p, rate, up=up)


def _edit(path: Path, fn) -> Path:
    path.write_text(fn(path.read_text()))
    return path


# ------------------------------------------------------------------------------------------------
# TRC content: tracebacks, silent garbage, misleading messages
# ------------------------------------------------------------------------------------------------

def _header_rate(text: str, rate: str) -> str:
    lines = text.split("\n")
    lines[2] = "\t".join([rate, rate] + lines[2].split("\t")[2:])
    return "\n".join(lines)


def _cell(text: str, row: int, col: int, value: str) -> str:
    lines = text.split("\n")
    cells = lines[5 + row].split("\t")
    cells[col] = value
    lines[5 + row] = "\t".join(cells)
    return "\n".join(lines)


TRC_CASES = {
    "rate_zero": (lambda t: _header_rate(t, "0"),
                  "header DataRate must be a frame rate in [0.001, 100000] Hz, got '0'; fix line 3"),
    "rate_negative": (lambda t: _header_rate(t, "-30"),
                      "header DataRate must be a frame rate in [0.001, 100000] Hz, got '-30'; fix line 3"),
    "rate_nan": (lambda t: _header_rate(t, "nan"), "header DataRate must be a finite number, got 'nan'"),
    "cut_last_row": (lambda t: t.rstrip("\n")[:-12], "the last row holds"),
    "huge_cell": (lambda t: _cell(t, 4, 5, "1e30"), "data row 5 (frame 5), marker Neck X = 1e+30"),
    "inf_cell": (lambda t: _cell(t, 2, 2, "inf"), "marker Head X = inf"),
    "nan_time": (lambda t: _cell(t, 3, 1, "nan"), "data row 4 has a missing or non-finite Frame# / Time"),
    "time_backwards": (lambda t: _cell(t, 3, 1, "-5"), "data row 4 has Time -5 s, not after row 3's 0.1 s"),
    "duplicate_names": (lambda t: t.replace("Neck", "Head", 1), "marker name 'Head' appears more than once"),
}


@pytest.mark.parametrize("case", list(TRC_CASES))
@pytest.mark.parametrize("command", ["ik", "augment"])
def test_malformed_trc_is_refused(tmp_path, capsys, case, command):
    edit, expect = TRC_CASES[case]
    src = _edit(_trc(tmp_path / "in.trc"), edit)
    out = tmp_path / "out.x"
    argv = [command, "--trc", src, "--out", out] + (["--height", 1.7, "--mass", 70] if command == "augment" else [])
    refused(capsys, argv, [src], [out], expect)


def test_trc_with_trailing_empty_cells_is_still_read(tmp_path):
    """OpenSim drops the empty cells of missing last markers: a short row that ends with a new line
    is not a truncation."""
    from humar_jax.io.trc import read_trc

    def drop_last_cell(text):
        lines = text.split("\n")
        lines[5] = lines[5].rsplit("\t", 1)[0]  # frame 1 without LAnkle's last coordinate
        return "\n".join(lines)

    trc = read_trc(_edit(_trc(tmp_path / "in.trc"), drop_last_cell))
    assert trc.num_frames == 10 and np.isnan(trc.xyz[0, -1, 2]) and np.isfinite(trc.xyz[1:]).all()


@pytest.mark.parametrize("case, make, expect", [
    ("all_nan", lambda: np.full((10, 8, 3), np.nan), "every coordinate of the TRC is missing"),
    ("upside_down", lambda: _person() * [1, 1, -1], "the TRC is upside down"),
    ("feet_missing", lambda: np.where(np.arange(8)[None, :, None] >= 6, np.nan, _person()), "foot markers are missing"),
])
def test_undetectable_up_axis_gets_the_true_reason(tmp_path, capsys, case, make, expect):
    src = _trc(tmp_path / "in.trc", p=make(), up="z")
    refused(capsys, ["ik", "--trc", src, "--out", tmp_path / "o.mot"], [src], [tmp_path / "o.mot"], expect)


@pytest.mark.parametrize("command", ["ik", "augment"])
def test_up_axis_contradicting_the_markers_is_refused(tmp_path, capsys, command):
    src = _trc(tmp_path / "z.trc", up="z")  # Z-up file; --up y would fit a person lying down
    argv = [command, "--trc", src, "--up", "y", "--out", tmp_path / "o.x"]
    argv += ["--height", 1.7, "--mass", 70] if command == "augment" else []
    if command == "augment":
        pytest.importorskip("flax")
    refused(capsys, argv, [src], [tmp_path / "o.x"], "so the file is Z-up")


def test_body_plot_static_up_axis_is_verified(tmp_path, capsys):
    """``body plot --static`` reads its TRC as ``ik`` does: an ``--up`` contradicting the markers is refused."""
    src = _trc(tmp_path / "z.trc", up="z")
    out = tmp_path / "b.png"
    refused(capsys, ["body", "plot", "--out", out, "--static", src, "--up", "y"], [src], [out], "so the file is Z-up")
    refused(capsys, ["body", "plot", "--out", out, "--up", "y"], [], [out], "--up is the up axis of the --static TRC")


@pytest.mark.parametrize("text, expect", [
    ("0:10", (0, 10)), (":4", (0, 4)), ("3:", (3, 10)),
    ("3-5", "must look like START:STOP"), ("5:5", "is empty"), ("4:2", "is empty"), ("8:12", "outside the file's 10"),
    ("-1:3", "outside the file's 10"),
])
def test_frame_ranges(text, expect):
    from humar_jax.validate import parse_frame_range

    if isinstance(expect, tuple):
        assert parse_frame_range(text, 10) == expect
    else:
        with pytest.raises(ConfigError, match=expect) as info:
            parse_frame_range(text, 10, option="--frames")
        assert str(info.value).startswith("--frames ")


# ------------------------------------------------------------------------------------------------
# options: values, sizes
# ------------------------------------------------------------------------------------------------

def _synth(out, *extra):
    return ["synth", "--out", out, "--no-progress", *extra]


OPTION_CASES = {
    "ik_iterations": (lambda d: ["ik", "--trc", d / "in.trc", "--out", d / "o.mot", "--iterations", 100000],
                      "--iterations must be a whole number in [1, 200]"),
    "ik_negative_weight": (lambda d: ["ik", "--trc", d / "in.trc", "--out", d / "o.mot", "--keypoint-weight", -1],
                           "--keypoint-weight must be in [0, 1000]"),
    "ik_nan_weight": (lambda d: ["ik", "--trc", d / "in.trc", "--out", d / "o.mot", "--keypoint-weight", "nan"],
                      "--keypoint-weight must be a finite number"),
    "augment_window": (lambda d: ["augment", "--trc", d / "in.trc", "--out", d / "o.trc", "--height", 1.7,
                                  "--mass", 70, "--window", 100000], "--window must be a whole number in [0, 600]"),
    "synth_subjects": (lambda d: _synth(d / "ds", "--subjects", 10**9), "--subjects must be a whole number in [1, 1000]"),
    "synth_duration_huge": (lambda d: _synth(d / "ds", "--duration-s", 1e9), "--duration-s must be in [0, 3600]"),
    "synth_duration_nan": (lambda d: _synth(d / "ds", "--duration-s", "nan"), "--duration-s must be a finite number"),
    "synth_total_frames": (lambda d: _synth(d / "ds", "--subjects", 1000, "--trials", 1000, "--duration-s", 60),
                           "frames, more than the 2e+07 allowed"),
    "synth_rate_nan": (lambda d: _synth(d / "ds", "--rate-hz", "nan"), "--rate-hz must be a finite number"),
    "synth_rate_range": (lambda d: _synth(d / "ds", "--rate-hz", 500), "--rate-hz must be a frame rate in [1, 120] Hz"),
    "demo_rate_range": (lambda d: ["demo", "--out", d / "demo", "--rate-hz", 5],
                        "--rate-hz must be a frame rate in [10, 60] Hz"),
    "demo_duration_nan": (lambda d: ["demo", "--out", d / "demo", "--duration-s", "nan"], "--duration-s must be a finite"),
    "demo_duration_huge": (lambda d: ["demo", "--out", d / "demo", "--duration-s", 1e9], "--duration-s must be in [12, 600]"),
    "triangulate_rate_nan": (lambda d: ["triangulate", "--calib", d / "c.toml", "--pose", d, "--out", d / "o.trc",
                                        "--rate", "nan"], "--rate must be a finite number"),
    "triangulate_rate_zero": (lambda d: ["triangulate", "--calib", d / "c.toml", "--pose", d, "--out", d / "o.trc",
                                         "--rate", 0], "--rate must be a frame rate in"),
    "triangulate_threshold": (lambda d: ["triangulate", "--calib", d / "c.toml", "--pose", d, "--out", d / "o.trc",
                                         "--likelihood-threshold", 2], "--likelihood-threshold must be in [0, 1]"),
    "triangulate_refine": (lambda d: ["triangulate", "--calib", d / "c.toml", "--pose", d, "--out", d / "o.trc",
                                      "--refine-steps", 10**6], "--refine-steps must be a whole number in [0, 100]"),
    "body_q_range": (lambda d: ["body", "plot", "--out", d / "b.png", "--q", "knee_flexion_r=400"],
                     "--q knee_flexion_r must be in [-10, 140]"),
    "body_q_nan": (lambda d: ["body", "plot", "--out", d / "b.png", "--q", "knee_flexion_r=nan"],
                   "--q knee_flexion_r must be a finite number"),
    "body_q_root": (lambda d: ["body", "plot", "--out", d / "b.png", "--q", "pelvis_ty=1e6"],
                    "--q pelvis_ty must be in [-10, 10]"),
    "body_height_nan": (lambda d: ["body", "plot", "--out", d / "b.png", "--height", "nan"], "must be a finite number"),
    "calib_square_nan": (lambda d: ["calibrate", "intrinsics", "--images", d, "--corners", 4, 7, "--square-mm", "nan",
                                    "--out", d / "o.toml"], "--square-mm must be a finite number"),
    "calib_corners": (lambda d: ["calibrate", "intrinsics", "--images", d, "--corners", 1, 7, "--square-mm", 60,
                                 "--out", d / "o.toml"], "--corners COLS must be a whole number in [2, 100]"),
    "synth_seed": (lambda d: _synth(d / "ds", "--seed", -1), "--seed must be a whole number in [0, 2**63 - 1]"),
    "demo_seed": (lambda d: ["demo", "--out", d / "demo", "--seed", -1], "--seed must be a whole number"),
    "argparse_int": (lambda d: _synth(d / "ds", "--subjects", "1e9"), "humar synth: argument --subjects: invalid int"),
    "body_format": (lambda d: ["body", "plot", "--out", d / "b.nope"], "the image format is told by the extension"),
    "train_epochs": (lambda d: ["augmenter", "train", "--keypoints", d / "in.trc", "--markers", d / "in.trc",
                                "--height", 1.7, "--mass", 70, "--out", d / "ck", "--epochs", 10**9],
                     "training epochs must be a whole number in [1, 10000]"),
}


@pytest.mark.parametrize("case", list(OPTION_CASES))
def test_out_of_range_options_are_refused_before_any_work(tmp_path, capsys, case):
    _trc(tmp_path / "in.trc")
    make, expect = OPTION_CASES[case]
    argv = make(tmp_path)
    outputs = [a for a in argv if isinstance(a, Path) and a.suffix in (".mot", ".trc", ".png", ".toml")
               and a.name != "in.trc" and a.name != "c.toml"] + [tmp_path / "ds", tmp_path / "demo", tmp_path / "ck"]
    refused(capsys, argv, [tmp_path / "in.trc"], outputs, expect)


def test_pose_folder_mistakes_are_refused(tmp_path, capsys):
    from test_triangulate_cli import _rig, _truth, _write_session

    folders = _write_session(tmp_path / "pose", _rig(), _truth())
    calib = _calib(tmp_path / "c.toml")
    base = ["triangulate", "--calib", calib]
    refused(capsys, base + ["--pose", folders[0], folders[0], folders[2], "--out", tmp_path / "o.trc"],
            [calib, *folders], [tmp_path / "o.trc"], "is given twice")
    inside = folders[0] / "cam01.9999.json"  # would be read back as a frame of camera 1
    refused(capsys, base + ["--pose", *folders, "--out", inside], [calib, *folders], [inside], "would be read as input")
    frame = folders[1] / "cam02.0003.json"
    data = json.loads(frame.read_text())
    data["people"][0]["pose_keypoints_2d"][3] = 1e30
    frame.write_text(json.dumps(data))
    refused(capsys, base + ["--pose", *folders, "--out", tmp_path / "o.trc"], [calib, *folders], [tmp_path / "o.trc"],
            "keypoint 1 is at (1e+30")


@pytest.mark.parametrize("extra, expect", [
    (["--floor", "0"], "--floor must be the camera's height above the floor in [0.01, 50] m, got 0.0"),
    (["--floor", "nan"], "--floor must be a finite number"),
    (["--floor", "1.2", "--pitch-deg", "95"],
     "--pitch-deg must be the camera's angle below the horizon in [-90, 90] degrees, got 95.0; down is positive"),
])
def test_world_from_camera_options_are_checked(tmp_path, capsys, extra, expect):
    calib = _calib(tmp_path / "c.toml")
    cams = _empty_cams(tmp_path)
    refused(capsys, ["triangulate", "--calib", calib, "--pose", *cams, "--out", tmp_path / "o.trc",
                     "--world-from-camera", 1, *extra], [calib], [tmp_path / "o.trc"], expect)


def test_json_frame_number_cannot_ask_for_gigabytes(tmp_path, capsys):
    from humar_jax.io import openpose_json

    folder = tmp_path / "cam01"
    folder.mkdir()
    person = {"people": [{"pose_keypoints_2d": [1.0, 2.0, 0.9] * 25}]}
    for n in (0, 50_000_000):
        (folder / f"cam01.{n}.json").write_text(json.dumps(person))
    with pytest.raises(InputFileError, match=r"span frame numbers 0 to 50000000 .* more than the 1e\+06"):
        openpose_json.read_cameras([folder])


# ------------------------------------------------------------------------------------------------
# clobbering and unwritable outputs
# ------------------------------------------------------------------------------------------------

def _calib(path: Path, scale: float = 1.0) -> Path:
    from test_triangulate_cli import _rig, _scaled

    from humar_jax.camera.io import write_calibration_toml

    return write_calibration_toml(path, _scaled(_rig(), scale))


def _empty_cams(root: Path) -> list[Path]:
    """Three pose folders for the three cameras of :func:`_calib` (the refusals come before reading them)."""
    cams = [root / f"cam{i}" for i in (1, 2, 3)]
    for c in cams:
        c.mkdir()
    return cams


def test_output_equal_to_an_input_is_refused(tmp_path, capsys):
    src = _trc(tmp_path / "in.trc")
    calib = _calib(tmp_path / "c.toml")
    cams = _empty_cams(tmp_path)
    link = tmp_path / "link.trc"
    link.symlink_to(src)
    cases = [
        (["ik", "--trc", src, "--out", src], "--out", "is also the input --trc"),
        (["ik", "--trc", src, "--out", link], "--out", "is also the input --trc"),  # through a link
        (["ik", "--trc", src, "--static-trc", tmp_path / "st.trc", "--out", tmp_path / "st.trc"], "", "input --static-trc"),
        (["augment", "--trc", src, "--height", 1.7, "--mass", 70, "--out", src], "", "is also the input --trc"),
        (["triangulate", "--calib", calib, "--pose", *cams, "--out", calib], "", "input --calib"),
        (["triangulate", "--calib", calib, "--pose", *cams, "--out", tmp_path / "a.trc", "--csv",
          tmp_path / "a.trc"], "", "--csv"),
        (["calibrate", "convert", calib, calib], "", "is also the input SRC"),
        (["calibrate", "extrinsics", "--calib", calib, "--points", tmp_path / "p.csv", "--out", calib], "", "input --calib"),
        (["augmenter", "train", "--keypoints", src, "--markers", src, "--height", 1.7, "--mass", 70, "--out", src],
         "", "is a file, not a folder"),
    ]
    for argv, _, expect in cases:
        refused(capsys, argv, [src, calib], [tmp_path / "a.trc", tmp_path / "st.trc"], expect)


def test_unwritable_output_is_refused_before_the_work(tmp_path, capsys):
    src = _trc(tmp_path / "in.trc")
    (tmp_path / "afile").write_text("x")
    refused(capsys, ["ik", "--trc", src, "--out", tmp_path / "afile" / "o.mot"], [src, tmp_path / "afile"], [],
            "is a file, not a folder")
    (tmp_path / "adir.mot").mkdir()
    refused(capsys, ["ik", "--trc", src, "--out", tmp_path / "adir.mot"], [src], [], "it is a folder")
    calib = _calib(tmp_path / "c.toml")
    cams = _empty_cams(tmp_path)  # the second output unwritable: refused before the first is written
    refused(capsys, ["triangulate", "--calib", calib, "--pose", *cams, "--out", tmp_path / "t.trc",
                     "--csv", tmp_path / "afile" / "t.csv"], [src, calib], [tmp_path / "t.trc"], "is a file")


def test_folder_and_missing_file_are_told_apart(tmp_path, capsys):
    (tmp_path / "d.trc").mkdir()
    refused(capsys, ["ik", "--trc", tmp_path / "d.trc", "--out", tmp_path / "o.mot"], [], [tmp_path / "o.mot"],
            "is a folder, not a file")
    refused(capsys, ["ik", "--trc", tmp_path / "none.trc", "--out", tmp_path / "o.mot"], [], [tmp_path / "o.mot"],
            "TRC file not found")
    (tmp_path / "c.toml").mkdir()
    refused(capsys, ["calibrate", "show", tmp_path / "c.toml"], [], [], "calibration file")


@pytest.mark.parametrize("scale, unit", [(100.0, "cm"), (1000.0, "mm")])
def test_calibration_in_cm_or_mm_gets_the_right_unit_advice(tmp_path, capsys, scale, unit):
    calib = _calib(tmp_path / "c.toml", scale)
    err = refused(capsys, ["calibrate", "show", calib], [calib], [], f"Pass `--units {unit}`")
    assert ("centimetres" if unit == "cm" else "millimetres") in err


def test_degenerate_extrinsics_points_are_refused(tmp_path, capsys):
    calib = _calib(tmp_path / "c.toml")
    rows = ["x_m,y_m,z_m,u_px,v_px"]
    rows += [f"{0.1 * i},{0.2 * i},{0.3 * i},{100 + 10 * i},{200 + 5 * i}" for i in range(6)]  # one line
    pts = tmp_path / "p.csv"
    pts.write_text("\n".join(rows) + "\n")
    argv = ["calibrate", "extrinsics", "--calib", calib, "--points", pts, "--cameras", "cam_01", "--out", tmp_path / "o.toml"]
    refused(capsys, argv, [calib, pts], [tmp_path / "o.toml"], "the 3D points are all the same or on one line")
    pts.write_text("x_m,y_m,z_m,u_px,v_px\n" + "1,2,3,4,5\n" * 6)
    refused(capsys, argv, [calib, pts], [tmp_path / "o.toml"], "all the same or on one line")
    pts.write_text("x_m,y_m,z_m,u_px,v_px\n" + "".join(f"{i},{i % 2},{1e30},{i},{i * i}\n" for i in range(6)))
    refused(capsys, argv, [calib, pts], [tmp_path / "o.toml"], "beyond 10000 m")


def test_triangulation_nothing_passes_writes_nothing(tmp_path, capsys):
    from test_triangulate_cli import _rig, _truth, _write_session

    rig = _rig()
    folders = _write_session(tmp_path / "pose", rig, _truth())  # confidences 0.9
    calib = _calib(tmp_path / "c.toml")
    argv = ["triangulate", "--calib", calib, "--pose", *folders, "--out", tmp_path / "o.trc", "--csv", tmp_path / "o.csv",
            "--likelihood-threshold", 0.95]
    refused(capsys, argv, [calib, *folders], [tmp_path / "o.trc", tmp_path / "o.csv"], "no point could be triangulated")
    assert not (tmp_path / "o.trc").exists() and not (tmp_path / "o.csv").exists()


def test_opensim_writes_no_log_next_to_the_model_it_loads(tmp_path, shared_data):
    """OpenSim changes into a model's folder while loading it and writes ``opensim.log`` there: the
    suite wrote into ``../shared/data``. ``import_opensim`` switches the log file off."""
    import shutil

    from conftest import import_opensim, require

    osim = import_opensim()
    model = tmp_path / "model" / "m.osim"
    model.parent.mkdir()
    shutil.copy(require(shared_data / "opencap_walk" / "LaiArnoldModified2017_poly_withArms_weldHand_scaled.osim"),
                model)
    osim.Model(str(model))
    assert sorted(p.name for p in model.parent.iterdir()) == ["m.osim"]


# ------------------------------------------------------------------------------------------------
# synth: a folder without a manifest, a file as --out
# ------------------------------------------------------------------------------------------------

def test_synth_never_replaces_files_outside_a_manifest(tmp_path, capsys):
    out = tmp_path / "ds"
    (out / "trials").mkdir(parents=True)
    mine = out / "trials" / "s01_t01.npz"
    mine.write_bytes(b"my own file")
    for extra in ([], ["--overwrite"]):
        refused(capsys, _synth(out, "--subjects", 1, "--trials", 1, "--duration-s", 20, *extra), [out], [],
                "belong to no dataset manifest")


def test_synth_out_that_is_a_file_is_an_output_error(tmp_path, capsys):
    (tmp_path / "afile").write_text("x")
    refused(capsys, _synth(tmp_path / "afile"), [tmp_path / "afile"], [],
            f"cannot write {tmp_path / 'afile'}: it is a file")
    refused(capsys, _synth(tmp_path / "afile" / "ds"), [tmp_path / "afile"], [], "afile is a file, not a folder")
    from humar_jax.errors import OutputFileError
    from humar_jax.synth.files import check_writable

    with pytest.raises(OutputFileError):
        check_writable(tmp_path / "afile" / "ds", overwrite=False)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["afile"]


def test_synth_keeps_unlisted_files_and_replaces_only_its_own(tmp_path, capsys):
    out = tmp_path / "ds"
    (out / "trials").mkdir(parents=True)
    other = out / "trials" / "s09_t09.npz"
    other.write_bytes(b"not a trial of any manifest")
    args = _synth(out, "--subjects", 1, "--trials", 2, "--duration-s", 20)
    assert main([str(a) for a in args]) == 0
    assert other.read_bytes() == b"not a trial of any manifest"
    assert sorted(p.name for p in (out / "trials").iterdir()) == ["s01_t01.npz", "s01_t02.npz", "s09_t09.npz"]
    # --overwrite with fewer trials removes the dataset's own stale trial, nothing else, no staging left
    assert main([str(a) for a in _synth(out, "--subjects", 1, "--trials", 1, "--duration-s", 20, "--overwrite")]) == 0
    assert sorted(p.name for p in (out / "trials").iterdir()) == ["s01_t01.npz", "s09_t09.npz"]
    assert sorted(p.name for p in out.iterdir()) == ["manifest.json", "trials"]
    capsys.readouterr()


def test_outputs_through_links_and_onto_devices(tmp_path, capsys):
    """A link is written through (the link stays, its target is replaced atomically); a device or a
    pipe is refused: renaming over ``/dev/stdout`` would replace the device entry itself."""
    real = tmp_path / "real.txt"
    real.write_text("old")
    link = tmp_path / "link.txt"
    link.symlink_to(real)
    safe.write_text(link, "new")
    assert link.is_symlink() and real.read_text() == "new"
    fifo = tmp_path / "pipe.mot"
    os.mkfifo(fifo)
    refused(capsys, ["ik", "--trc", _trc(tmp_path / "in.trc"), "--out", fifo], [tmp_path / "in.trc"], [],
            "it is not a regular file")
    assert fifo.exists() and not fifo.is_file()
