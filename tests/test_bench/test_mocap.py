"""bench/mocap.py: BVH reading, forward kinematics against hand-computed positions, the tracker
name mapping of several labs' skeletons, and a run end to end on a small file."""

from __future__ import annotations

import importlib.util
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[2]


def _bench():
    spec = importlib.util.spec_from_file_location("bench_mocap", ROOT / "bench" / "mocap.py")
    mod = importlib.util.module_from_spec(spec)
    sys.modules["bench_mocap"] = mod  # dataclasses look their module up
    spec.loader.exec_module(mod)
    return mod


ROT = "Zrotation Yrotation Xrotation"
#: (name, parent, offset, channels): a small body in CMU's naming; LeftLeg turns Y, X, Z
JOINTS = [
    ("Hips", None, (0, 0, 0), "Xposition Yposition Zposition " + ROT),
    ("LeftUpLeg", "Hips", (1, 0, 0), "Zrotation Xrotation Yrotation"),
    ("LeftLeg", "LeftUpLeg", (0, -2, 0), "Yrotation Xrotation Zrotation"),
    ("LeftFoot", "LeftLeg", (0, -2, 0), ROT),
    ("RightUpLeg", "Hips", (-1, 0, 0), ROT),
    ("RightLeg", "RightUpLeg", (0, -2, 0), ROT),
    ("RightFoot", "RightLeg", (0, -2, 0), ROT),
    ("Spine", "Hips", (0, 1, 0), "Xposition Yposition Zposition " + ROT),
    ("Spine1", "Spine", (0, 1, 0), ROT),
    ("Neck", "Spine1", (0, 1, 0), ROT),
    ("Head", "Neck", (0, 0.5, 0), ROT),
    ("LeftShoulder", "Spine1", (0.5, 0.8, 0), ROT),  # a clavicle: LeftArm is the shoulder
    ("LeftArm", "LeftShoulder", (1, 0, 0), ROT),
    ("LeftForeArm", "LeftArm", (1.5, 0, 0), ROT),
    ("LeftHand", "LeftForeArm", (1.2, 0, 0), ROT),
    ("RightShoulder", "Spine1", (-0.5, 0.8, 0), ROT),
    ("RightArm", "RightShoulder", (-1, 0, 0), ROT),
    ("RightForeArm", "RightArm", (-1.5, 0, 0), ROT),
    ("RightHand", "RightForeArm", (-1.2, 0, 0), ROT),
]


def bvh_text(motion: np.ndarray, frame_time: float) -> str:
    lines = ["HIERARCHY"]

    def write(name, depth):
        _, parent, off, chans = next(j for j in JOINTS if j[0] == name)
        pad = "  " * depth
        lines.append(f"{pad}{'ROOT' if parent is None else 'JOINT'} {name}")
        lines.append(pad + "{")
        lines.append(f"{pad}  OFFSET {off[0]} {off[1]} {off[2]}")
        lines.append(f"{pad}  CHANNELS {len(chans.split())} {chans}")
        children = [j[0] for j in JOINTS if j[1] == name]
        for c in children:
            write(c, depth + 1)
        if not children:
            lines.extend([f"{pad}  End Site", f"{pad}  {{", f"{pad}    OFFSET 0 0 1", f"{pad}  }}"])
        lines.append(pad + "}")

    write("Hips", 0)
    lines += ["MOTION", f"Frames: {len(motion)}", f"Frame Time: {frame_time}"]
    lines += [" ".join(f"{v:.6f}" for v in row) for row in motion]
    return "\n".join(lines) + "\n"


def channel_columns() -> dict[tuple[str, str], int]:
    cols, c = {}, 0
    for name, _, _, chans in JOINTS:
        for ch in chans.split():
            cols[(name, ch)] = c
            c += 1
    return cols


def one_frame() -> np.ndarray:
    """Root at (1, 2, 3) turned 90 deg about z; LeftUpLeg 90 about x; LeftLeg 90 about y, then
    90 about x (its order Y X Z); Spine's position channels (0, 1.5, 0) in place of its offset."""
    cols = channel_columns()
    row = np.zeros(len(cols))
    for (name, ch), v in {
        ("Hips", "Xposition"): 1.0,
        ("Hips", "Yposition"): 2.0,
        ("Hips", "Zposition"): 3.0,
        ("Hips", "Zrotation"): 90.0,
        ("LeftUpLeg", "Xrotation"): 90.0,
        ("LeftLeg", "Yrotation"): 90.0,
        ("LeftLeg", "Xrotation"): 90.0,
        ("Spine", "Yposition"): 1.5,
    }.items():
        row[cols[(name, ch)]] = v
    return row[None]


def moving(frames: int, seed: int = 0) -> np.ndarray:
    """A walk-like motion: the root drifts, every rotation a sine of its own."""
    rng = np.random.default_rng(seed)
    cols = channel_columns()
    t = np.arange(frames) / frames
    motion = np.zeros((frames, len(cols)))
    for (_, ch), c in cols.items():
        if ch.endswith("rotation"):
            amp = rng.uniform(10, 40)
            motion[:, c] = amp * np.sin(2 * np.pi * rng.uniform(1, 3) * t + rng.uniform(0, 6))
    motion[:, cols[("Hips", "Xposition")]] = 3 * t
    motion[:, cols[("Hips", "Yposition")]] = 4.0
    motion[:, cols[("Spine", "Yposition")]] = 1.0  # the offset, as an exporter writes it
    return motion


def test_forward_kinematics_matches_hand_computed_positions(tmp_path):
    m = _bench()
    path = tmp_path / "one.bvh"
    path.write_text(bvh_text(one_frame(), 1 / 30))
    sk = m.read_bvh(path)
    assert sk.names == [j[0] for j in JOINTS]
    assert sk.channels[2] == ["Yrotation", "Xrotation", "Zrotation"]
    pos = m.forward_kinematics(sk)[0]
    at = {n: pos[i] for i, n in enumerate(sk.names)}
    # Rz(90) maps x -> y; Rx(90) maps y -> z; Ry(90) maps z -> x
    np.testing.assert_allclose(at["Hips"], [1, 2, 3], atol=1e-9)
    np.testing.assert_allclose(at["LeftUpLeg"], [1, 3, 3], atol=1e-9)  # + Rz (1, 0, 0)
    np.testing.assert_allclose(at["LeftLeg"], [1, 3, 1], atol=1e-9)  # + Rz Rx (0, -2, 0)
    # + Rz Rx Ry Rx (0, -2, 0) = Rz Rx Ry (0, 0, -2) = Rz Rx (-2, 0, 0) = (0, -2, 0);
    # the order X Y would give (0, 0, -2) and the foot at (1, 3, -1)
    np.testing.assert_allclose(at["LeftFoot"], [1, 1, 1], atol=1e-9)
    np.testing.assert_allclose(at["RightUpLeg"], [1, 1, 3], atol=1e-9)  # + Rz (-1, 0, 0)
    np.testing.assert_allclose(at["Spine"], [-0.5, 2, 3], atol=1e-9)  # + Rz (0, 1.5, 0)
    np.testing.assert_allclose(at["Spine1"], [-1.5, 2, 3], atol=1e-9)


def test_bone_lengths_stay_fixed_and_rotation_order_matters(tmp_path):
    m = _bench()
    motion = moving(50)
    path = tmp_path / "walk.bvh"
    path.write_text(bvh_text(motion, 1 / 60))
    sk = m.read_bvh(path)
    pos = m.forward_kinematics(sk)
    n = sk.names
    for child, parent, off, _ in JOINTS[1:]:
        if child == "Spine":
            continue  # its position channels stand in for the offset
        d = np.linalg.norm(pos[:, n.index(child)] - pos[:, n.index(parent)], axis=-1)
        np.testing.assert_allclose(d, np.linalg.norm(off), rtol=1e-9)
    text = path.read_text().replace(
        "CHANNELS 3 Yrotation Xrotation Zrotation", "CHANNELS 3 Xrotation Yrotation Zrotation"
    )
    swapped = m.forward_kinematics(m.parse_bvh(text))
    foot = n.index("LeftFoot")
    assert np.abs(swapped[:, foot] - pos[:, foot]).max() > 0.1


def _tracker(m, parents_of: dict[str, str | None]) -> dict[str, str]:
    names = list(parents_of)
    parents = [names.index(p) if p else -1 for p in parents_of.values()]
    return {k: names[j] for k, j in m.tracker_joints(names, parents).items()}


def _chain(*names, parent=None) -> dict:
    out = {}
    for n in names:
        out[n] = parent
        parent = n
    return out


def test_tracker_names_of_several_conventions():
    m = _bench()
    cmu = (
        _chain("Hips", "LHipJoint", "LeftUpLeg", "LeftLeg", "LeftFoot", "LeftToeBase")
        | _chain("RHipJoint", "RightUpLeg", "RightLeg", "RightFoot", "RightToeBase", parent="Hips")
        | _chain("LowerBack", "Spine", "Spine1", "Neck", "Neck1", "Head", parent="Hips")
        | _chain("LeftShoulder", "LeftArm", "LeftForeArm", "LeftHand", "LThumb", parent="Spine1")
        | _chain("RightShoulder", "RightArm", "RightForeArm", "RightHand", parent="Spine1")
    )
    got = _tracker(m, cmu)
    assert len(got) == 18
    assert got["hip_l"] == "LeftUpLeg" and got["knee_r"] == "RightLeg"
    assert got["ankle_l"] == "LeftFoot" and got["toe_r"] == "RightToeBase"
    assert got["shoulder_l"] == "LeftArm"  # not the clavicle LeftShoulder
    assert got["elbow_r"] == "RightForeArm" and got["wrist_l"] == "LeftHand"
    assert got["thorax"] == "Spine1" and got["neck"] == "Neck" and got["head"] == "Head"
    assert "LHipJoint" not in got.values() and "LeftShoulder" not in got.values()

    readme = (  # the names of /work/shared/data/mocap/README.md
        _chain("Hips", "LHipJoint", "LeftHip", "LeftKnee", "LeftAnkle", "LeftToe")
        | _chain("RHipJoint", "RightHip", "RightKnee", "RightAnkle", "RightToe", parent="Hips")
        | _chain("lowerback", "Chest", "Chest2", "lowerneck", "Neck", "Head", parent="Hips")
        | _chain("LeftCollar", "LeftShoulder", "LeftElbow", "LeftWrist", "lhand", parent="Chest2")
        | _chain("RightCollar", "RightShoulder", "RightElbow", "RightWrist", parent="Chest2")
    )
    got = _tracker(m, readme)
    assert len(got) == 18
    assert got["pelvis"] == "Hips" and got["hip_l"] == "LeftHip" and got["toe_l"] == "LeftToe"
    assert got["shoulder_l"] == "LeftShoulder" and got["wrist_l"] == "LeftWrist"
    assert got["thorax"] == "Chest2" and got["neck"] == "Neck"

    asf = (  # lowercase, one-letter sides
        _chain("root", "lhipjoint", "lfemur", "ltibia", "lfoot", "ltoes")
        | _chain("rhipjoint", "rfemur", "rtibia", "rfoot", "rtoes", parent="root")
        | _chain(
            "lowerback", "upperback", "thorax", "lowerneck", "upperneck", "head", parent="root"
        )
        | _chain("lclavicle", "lhumerus", "lradius", "lwrist", "lhand", parent="thorax")
        | _chain("rclavicle", "rhumerus", "rradius", "rwrist", parent="thorax")
    )
    got = _tracker(m, asf)
    assert len(got) == 18
    assert got["hip_r"] == "rfemur" and got["knee_l"] == "ltibia" and got["ankle_l"] == "lfoot"
    assert got["shoulder_r"] == "rhumerus" and got["elbow_l"] == "lradius"
    assert got["wrist_l"] == "lwrist" and got["neck"] == "upperneck"
    assert got["pelvis"] == "root" and got["thorax"] == "thorax"
    assert "lowerback" not in got.values()  # "l" + "owerback" is no side

    underscore = (  # suffixed sides, a namespace, numbered spine joints
        _chain("rig:pelvis", "rig:thigh_l", "rig:calf_l", "rig:foot_l", "rig:ball_l")
        | _chain("rig:thigh_r", "rig:calf_r", "rig:foot_r", parent="rig:pelvis")
        | _chain("rig:spine_01", "rig:spine_02", "rig:neck_01", "rig:head", parent="rig:pelvis")
        | _chain("rig:clavicle_l", "rig:upperarm_l", "rig:lowerarm_l", parent="rig:spine_02")
        | _chain("rig:hand_l", parent="rig:lowerarm_l")
    )
    got = _tracker(m, underscore)
    assert got["hip_l"] == "rig:thigh_l" and got["knee_l"] == "rig:calf_l"
    assert got["ankle_l"] == "rig:foot_l" and got["toe_l"] == "rig:ball_l"
    assert got["shoulder_l"] == "rig:upperarm_l" and got["wrist_l"] == "rig:hand_l"
    assert got["elbow_l"] == "rig:lowerarm_l"
    assert got["neck"] == "rig:neck_01" and got["thorax"] == "rig:spine_02"
    assert "toe_r" not in got and "shoulder_r" not in got  # not in this skeleton
    assert "rig:clavicle_l" not in got.values() and "rig:spine_01" not in got.values()

    mixed = (  # prefixes and suffixes of any case and separator; Kinect's foot is a toe
        _chain("SpineBase", "HipLeft", "KneeLeft", "AnkleLeft", "FootLeft")
        | _chain("R_Hip", "r_knee", "RIGHT_ANKLE", parent="SpineBase")
        | _chain("SpineMid", "SpineShoulder", "Neck", "Head", parent="SpineBase")
        | _chain("l_shoulder", "Left_Elbow", "LEFTWRIST", "HandLeft", parent="SpineShoulder")
        | _chain("shoulder.R", "elbow.R", "wrist.R", parent="SpineShoulder")
    )
    got = _tracker(m, mixed)
    assert got == {
        "pelvis": "SpineBase",
        "hip_l": "HipLeft",
        "hip_r": "R_Hip",
        "knee_l": "KneeLeft",
        "knee_r": "r_knee",
        "ankle_l": "AnkleLeft",
        "ankle_r": "RIGHT_ANKLE",
        "toe_l": "FootLeft",
        "thorax": "SpineShoulder",
        "neck": "Neck",
        "head": "Head",
        "shoulder_l": "l_shoulder",
        "shoulder_r": "shoulder.R",
        "elbow_l": "Left_Elbow",
        "elbow_r": "elbow.R",
        "wrist_l": "LEFTWRIST",
        "wrist_r": "wrist.R",
    }


def test_kept_links_join_each_joint_to_its_nearest_kept_ancestor():
    m = _bench()
    names = [j[0] for j in JOINTS]
    parents = [names.index(j[1]) if j[1] else -1 for j in JOINTS]
    joints = m.tracker_joints(names, parents)
    kept = list(joints.values())
    links = {
        tuple(sorted((list(joints)[a], list(joints)[b]))) for a, b in m.kept_links(parents, kept)
    }
    # no toes in this file: 16 tracker joints, a tree of 15 links; Spine and the clavicles
    # are dropped, so the thorax (Spine1) links to the pelvis and to the shoulders
    assert len(kept) == 16 and len(links) == 15
    assert ("pelvis", "thorax") in links and ("shoulder_l", "thorax") in links
    assert ("hip_l", "pelvis") in links and ("head", "neck") in links
    assert ("hip_l", "hip_r") not in links


def test_resample_and_clips():
    m = _bench()
    t = np.arange(121) / 120.0
    x = np.stack([t, 2 * t, -t], -1)[:, None]  # [121, 1, 3], linear in time
    y = m.resample(x, 1 / 120, 30)
    assert y.shape == (31, 1, 3)
    np.testing.assert_allclose(y[:, 0, 0], np.arange(31) / 30, atol=1e-12)
    assert m.clip_starts(311, 200, 3) == [0, 56, 111]
    assert m.clip_starts(311, 200, 1) == [0]
    assert m.clip_starts(150, 200, 3) == [0]


def test_runs_end_to_end_on_a_small_file(tmp_path):
    path = tmp_path / "walk.bvh"
    path.write_text(bvh_text(moving(160), 1 / 60))  # 80 frames at 30 Hz
    out = tmp_path / "mocap.json"
    done = subprocess.run(
        [sys.executable, "-m", "bench.mocap", str(path), "--frames", "60"]
        + ["--clips", "2", "--json", str(out)],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert done.returncode == 0, done.stderr
    lines = dict(line.split("=", 1) for line in done.stdout.splitlines())
    assert lines["keypoints"] == "16" and lines["links"] == "15" and lines["clips"] == "2"
    assert lines["clip_frames"] == "0+60,20+60"
    for view in ("3d", "front", "side", "tilt30"):
        for suffix in ("", "_noisy"):
            f1 = float(lines[f"f1_{view}{suffix}"])
            assert 0.0 <= f1 <= 1.0
            assert 0.0 <= float(lines[f"f1_{view}{suffix}_rigid_excluded"]) <= 1.0
    assert "hip_l-hip_r" in lines["rigid_nonlinks"]  # two sites on the pelvis
    doc = json.loads(out.read_text())
    assert len(doc["clips"]) == 2
    v = doc["clips"][0]["views"]["front"]["clean"]
    p = np.array(v["probabilities"])
    assert p.shape == (16, 16) and np.allclose(p, p.T)
    tp, fp, fn = (v["all"][k] for k in ("tp", "fp", "fn"))
    assert tp + fn == 15 and len(v["all"]["false"]) == fp


@pytest.mark.parametrize(
    "content, message",
    [(None, "no such file"), ("x,y\n1,2\n", "not a BVH"), ("HIERARCHY\nROOT Hips\n{\n", "MOTION")],
)
def test_bad_input_is_one_line_and_exit_2(tmp_path, capsys, content, message):
    m = _bench()
    path = tmp_path / "bad.bvh"
    if content is not None:
        path.write_text(content)
    assert m.main([str(path)]) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and message in err


def test_generated_people_are_scored_against_their_own_skeletons(capsys):
    m = _bench()
    people = m.generated_people(2, seed=3, frames=100, fps=50.0, big_moves=1.0)
    assert [fd["stem"] for fd in people] == ["people", "people"]
    for fd in people:
        (clip,) = fd["clips"]
        assert clip.shape == (100, len(fd["joints"]), 3)
        # a person's tree: one link fewer than keypoints, every link between two of them
        assert len(fd["links"]) == len(fd["joints"]) - 1
        assert {"pelvis", "thorax", "hip_l", "knee_r", "wrist_l"} <= set(fd["joints"])
    assert "toe_l" in people[1]["joints"] and "spine" in people[0]["joints"]
    # a still trunk: the pelvis, thorax and neck of every person keep their distances
    stiff = m.generated_people(2, seed=3, frames=100, fps=50.0, big_moves=0.0, still_trunk=1.0)
    for fd in stiff:
        (clip,) = fd["clips"]
        j = fd["joints"]
        d = np.linalg.norm(clip[:, j["pelvis"]] - clip[:, j["neck"]], axis=-1)
        assert d.std() < 1e-9 * d.mean()
    # a low thorax: nearer the pelvis than the same people's, the rest of the skeleton theirs
    low = m.generated_people(2, seed=3, frames=100, fps=50.0, big_moves=0.0, low_thorax=1.0)
    for fd, ref in zip(low, stiff):
        assert fd["links"] == ref["links"]
        j = fd["joints"]

        def trunk(c, j=j):
            return np.linalg.norm(c[:, j["pelvis"]] - c[:, j["thorax"]], axis=-1).mean()

        assert trunk(fd["clips"][0]) < 0.9 * trunk(ref["clips"][0])
    # a high pelvis: farther above the hips than the same people's, the skeleton theirs
    high = m.generated_people(2, seed=3, frames=100, fps=50.0, big_moves=0.0, high_pelvis=1.0)
    plain = m.generated_people(2, seed=3, frames=100, fps=50.0, big_moves=0.0)
    for fd, ref in zip(high, plain):
        assert fd["links"] == ref["links"]
        j = fd["joints"]

        def hip(c, j=j):
            return np.linalg.norm(c[:, j["pelvis"]] - c[:, j["hip_l"]], axis=-1).mean()

        assert hip(fd["clips"][0]) > hip(ref["clips"][0])
    assert m.main(["--people", "2", "--people-seed", "3", "--frames", "100", "--fps", "50"]) == 0
    lines = dict(line.split("=", 1) for line in capsys.readouterr().out.splitlines())
    assert lines["files"] == "0" and lines["people"] == "2" and lines["clips"] == "2"
    assert 0.9 <= float(lines["f1_3d"]) <= 1.0  # the shipped model reads people in 3-D
    wrong = lines["false_side"] + "," + lines["missed_side"]
    assert all(p.startswith("people/") for p in wrong.split(",") if p not in ("", "none"))


@pytest.mark.parametrize(
    "args, message",
    [([], "give BVH files or --people"), (["--people", "1", "--big-moves", "2"], "--big-moves"),
     (["--people", "1", "--still-trunk", "-1"], "--still-trunk"),
     (["--people", "1", "--low-thorax", "2"], "--low-thorax"),
     (["--people", "1", "--high-pelvis", "-1"], "--high-pelvis"),
     (["--people", "1", "--frames", "50"], "at least 2 s")],
)  # fmt: skip
def test_bad_people_arguments_are_one_line_and_exit_2(capsys, args, message):
    assert _bench().main(args) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and message in err
