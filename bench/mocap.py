"""The default model on human motion capture: BVH files through forward kinematics, scored
against the skeleton a pose tracker would give, in 3-D and in camera views.

    python -m bench.mocap [FILE.bvh ...] [--people N [--people-seed 0] [--big-moves 0]
                                          [--still-trunk 0] [--still-girdle 0] [--low-thorax 0]]
                          [--clips 3] [--frames 200] [--fps 30]
                          [--noise 0.01] [--rigid-cv 0.01] [--model NAME | FILE.pt]
                          [--threshold 0.5] [--facing subject|bvh] [--up auto|x|y|z|-x|-y|-z]
                          [--threads 1] [--json OUT.json]

Each file's HIERARCHY is read (ROOT / JOINT / End Site, OFFSET, CHANNELS in any order; a
position channel gives the joint's translation on its axis in place of the OFFSET, rotation
channels are applied in the order listed, R = R_1 R_2 R_3 about the parent's axes) and its
MOTION through forward kinematics to world joint positions. The joints a pose tracker gives
(pelvis, hips, knees, ankles, toes, thorax, neck, head, shoulders, elbows, wrists; 18 at most)
are found by name (`tracker_joints`: CMU's LeftUpLeg / LeftLeg / LeftFoot / LeftToeBase /
LeftArm / LeftForeArm / LeftHand, LeftHip / LeftKnee / LeftAnkle / LeftToe / LeftShoulder /
LeftElbow / LeftWrist, Unreal's thigh_l / calf_l / upperarm_l, the ASF-style lfemur /
ltibia / lhumerus / lradius, Kinect's KneeLeft, ...; the thorax is the joint where the arms and
the neck branch when no joint is named for it); every other joint is dropped. The truth is the
BVH tree restricted to the kept joints: each kept joint linked to its nearest kept ancestor.

The positions are resampled to `--fps` (linear, from Frame Time) and cut into `--clips` clips
of `--frames` frames spread evenly over the file (one shorter clip where the file is shorter).
Every clip is scored in four views, clean and with tracker noise (Gaussian, sigma `--noise`
times the mean link length in that view's image):

- `3d`: the world positions as they are;
- `front`, `side`: orthographic, the vertical axis of the BVH kept up (found from the head
  above the pelvis, or `--up`); `front` looks at the subject's front (its left-right axis,
  hips and shoulders averaged over the clip, along image x; `--facing bvh` looks along a
  horizontal axis of the file instead), `side` from its left;
- `tilt30`: the front view from 30 degrees above, perspective 0.3 (arms.camera; the camera
  keeps the whole clip in view: its extent is the clip's bounding box).

The predicted links are those the API claims (`StructureResult.adjacency` at `--threshold`).
Printed, pooled over all clips of all files (name=value lines): `f1_<view>` and
`f1_<view>_noisy`; `f1_<view>[_noisy]_rigid_excluded`, the F1 leaving out the pairs that are
rigid in 3-D and not linked (two sites on one body, such as the two hips on the pelvis: the
coefficient of variation of their 3-D distance over the clip below `--rigid-cv`, 1 %);
`false_<view>[_noisy]` and `missed_<view>[_noisy]`, the pairs it got wrong (tracker names,
`a-b:clips`, `*` on a rigid non-link). Per file: the joint each tracker name took, the dropped
joints and the rigid non-links. `--json` writes every number, per clip and view, with the
probabilities.

`--people N` adds N people drawn by the bodies generator (`python -m arms dataset=bodies`'s
people, `arms.body_episodes.accepted_run` of seed [`--people-seed`, i], `--frames` frames at
`--fps`, half of them with a spine keypoint, half with toes; `--big-moves` the share whose limbs
pass through big poses, `--still-trunk` the share whose spine and neck base keep still,
`--still-girdle` the share whose collar bones do, `--low-thorax` the share whose thorax sits
low on the chest, `--high-pelvis` the share whose pelvis keypoint sits high above the hips:
`dataset.big_moves`, `dataset.still_trunk`, `dataset.still_girdle`, `dataset.low_thorax`,
`dataset.high_pelvis`) as one clip each, scored in the same views against their own skeletons:
the walk's views on many bodies of the kind, whose errors one clip cannot rank. Their wrong
pairs are listed as `people/a-b`.

Bad input (a missing file, not a BVH, no tracker joints in it, an unknown model, neither files
nor people): one line on stderr, exit 2.
"""

from __future__ import annotations

import argparse
import json
import math
import re
import sys
from collections import Counter
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from bench.common import load_model

#: the tracker's joints, in output order ("_l" / "_r": the subject's left / right)
TRACKER_JOINTS = (
    "pelvis",
    "hip_l",
    "hip_r",
    "knee_l",
    "knee_r",
    "ankle_l",
    "ankle_r",
    "toe_l",
    "toe_r",
    "thorax",
    "neck",
    "head",
    "shoulder_l",
    "shoulder_r",
    "elbow_l",
    "elbow_r",
    "wrist_l",
    "wrist_r",
)

#: body-part words of joints with a side -> [(tracker joint, priority)], lower priority first.
#: One word may serve two joints (a foot is the ankle, or the toe where an ankle is named).
SIDED_WORDS = {
    "upleg": [("hip", 0)],
    "upperleg": [("hip", 0)],
    "thigh": [("hip", 0)],
    "femur": [("hip", 0)],
    "hip": [("hip", 1)],
    "lowleg": [("knee", 0)],
    "lowerleg": [("knee", 0)],
    "shin": [("knee", 0)],
    "calf": [("knee", 0)],
    "tibia": [("knee", 0)],
    "knee": [("knee", 0)],
    "leg": [("knee", 1)],
    "ankle": [("ankle", 0)],
    "foot": [("ankle", 1), ("toe", 2)],
    "toebase": [("toe", 0)],
    "toe": [("toe", 0)],
    "toes": [("toe", 0)],
    "ball": [("toe", 1)],
    "upperarm": [("shoulder", 0)],
    "uparm": [("shoulder", 0)],
    "humerus": [("shoulder", 0)],
    "arm": [("shoulder", 1)],
    "shoulder": [("shoulder", 2)],  # below "arm": in CMU's LeftShoulder-LeftArm, a clavicle
    "forearm": [("elbow", 0)],
    "lowerarm": [("elbow", 0)],
    "lowarm": [("elbow", 0)],
    "radius": [("elbow", 0)],
    "elbow": [("elbow", 0)],
    "wrist": [("wrist", 0)],
    "hand": [("wrist", 1)],
}
#: words of joints without a side
CENTRAL_WORDS = {
    "hips": [("pelvis", 0)],
    "pelvis": [("pelvis", 0)],
    "hip": [("pelvis", 1)],
    "spinebase": [("pelvis", 1)],
    "root": [("pelvis", 2)],
    "thorax": [("thorax", 0)],
    "spineshoulder": [("thorax", 0)],
    "upperchest": [("thorax", 1)],
    "neck": [("neck", 0)],
    "upperneck": [("neck", 1)],
    "lowerneck": [("neck", 2)],
    "head": [("head", 0)],
    "skull": [("head", 1)],
}
SIDES = {"left": "l", "right": "r", "l": "l", "r": "r"}

VIEWS = ("3d", "front", "side", "tilt30")


class BVHError(ValueError):
    """A file that cannot be read as BVH; the message is one line."""


@dataclass
class Skeleton:
    """A BVH file: joints in file order (a parent before its children)."""

    names: list[str]
    parents: list[int]  # -1 for a root
    offsets: np.ndarray  # [J, 3]
    channels: list[list[str]]  # per joint, e.g. ["Xposition", ..., "Zrotation", ...]
    frame_time: float
    motion: np.ndarray  # [F, sum of channel counts]

    def depth(self, j: int) -> int:
        d = 0
        while self.parents[j] >= 0:
            j, d = self.parents[j], d + 1
        return d


# -- reading ------------------------------------------------------------------------------------


def _hierarchy_tokens(lines: list[str]) -> list[str]:
    """Tokens of the HIERARCHY part; a ROOT / JOINT line gives its keyword and its whole name
    (names may hold spaces, as in 3ds Max's "Bip01 L Thigh")."""
    out = []
    for line in lines:
        s = line.strip()
        word = s.split(None, 1)[0] if s else ""
        if word in ("ROOT", "JOINT"):
            name = s[len(word) :].strip()
            brace = name.endswith("{")
            name = name[:-1].strip() if brace else name
            if not name:
                raise BVHError(f"a {word} without a name")
            out += [word, name] + (["{"] if brace else [])
        else:
            out += s.replace("{", " { ").replace("}", " } ").split()
    return out


def parse_bvh(text: str) -> Skeleton:
    """A BVH file's text -> Skeleton; BVHError for anything else."""
    lines = text.splitlines()
    starts = [n for n, line in enumerate(lines) if line.strip()]
    if not starts or lines[starts[0]].strip().upper() != "HIERARCHY":
        raise BVHError("not a BVH file (it does not start with HIERARCHY)")
    try:
        m = next(n for n, line in enumerate(lines) if line.strip().upper() == "MOTION")
    except StopIteration:
        raise BVHError("no MOTION section") from None
    tokens = _hierarchy_tokens(lines[starts[0] + 1 : m])
    names, parents, offsets, channels = [], [], [], []
    pos = 0

    def take(expected: str | None = None) -> str:
        nonlocal pos
        if pos >= len(tokens):
            raise BVHError("the HIERARCHY ends inside a joint")
        tok = tokens[pos]
        pos += 1
        if expected is not None and tok != expected:
            raise BVHError(f"expected '{expected}' in the HIERARCHY, found '{tok}'")
        return tok

    def number(tok: str) -> float:
        try:
            return float(tok)
        except ValueError:
            raise BVHError(f"'{tok}' in the HIERARCHY is not a number") from None

    def joint(parent: int) -> None:
        names.append(take())
        parents.append(parent)
        me = len(names) - 1
        take("{")
        offsets.append([0.0, 0.0, 0.0])
        channels.append([])
        while True:
            tok = take()
            if tok == "}":
                return
            if tok == "OFFSET":
                offsets[me] = [number(take()) for _ in range(3)]
            elif tok == "CHANNELS":
                n = number(take())
                chans = [take() for _ in range(int(n))]
                for c in chans:
                    if c.lower() not in {
                        f"{a}{k}" for a in "xyz" for k in ("position", "rotation")
                    }:
                        raise BVHError(f"unknown channel '{c}' of joint '{names[me]}'")
                channels[me] = chans
            elif tok == "JOINT":
                joint(me)
            elif tok == "End":
                take("Site")
                take("{")
                depth = 1
                while depth:  # an End Site holds its OFFSET only; it is no joint
                    t = take()
                    depth += {"{": 1, "}": -1}.get(t, 0)
            else:
                raise BVHError(f"unexpected '{tok}' in joint '{names[me]}'")

    while pos < len(tokens):
        take("ROOT")
        joint(-1)
    if not names:
        raise BVHError("the HIERARCHY holds no joint")
    frames, frame_time, data_start = None, None, None
    for n in range(m + 1, len(lines)):
        s = lines[n].strip()
        low = s.lower()
        if low.startswith("frames:"):
            frames = s.split(":", 1)[1].strip()
        elif low.startswith("frame time:"):
            frame_time = s.split(":", 1)[1].strip()
            data_start = n + 1
            break
        elif s:
            break
    if frames is None or frame_time is None:
        raise BVHError("MOTION lacks its 'Frames:' and 'Frame Time:' lines")
    try:
        n_frames, dt = int(frames), float(frame_time)
        values = np.array(" ".join(lines[data_start:]).split(), dtype=np.float64)
    except ValueError:
        raise BVHError("the MOTION data is not numeric") from None
    if not (dt > 0 and math.isfinite(dt)):
        raise BVHError(f"Frame Time {frame_time} is not a positive number of seconds")
    width = sum(len(c) for c in channels)
    if width == 0:
        raise BVHError("no joint has channels")
    if values.size % width:
        raise BVHError(f"the MOTION data ({values.size} values) is not rows of {width} channels")
    motion = values.reshape(-1, width)[: max(n_frames, 0)]
    if len(motion) == 0:
        raise BVHError("the MOTION section holds no frames")
    if not np.isfinite(motion).all():
        raise BVHError("the MOTION data holds non-finite values")
    return Skeleton(names, parents, np.array(offsets, np.float64), channels, dt, motion)


def read_bvh(path) -> Skeleton:
    path = Path(path)
    if not path.is_file():
        raise BVHError(f"{path}: no such file")
    try:
        text = path.read_text(encoding="utf-8", errors="replace")
    except OSError as e:
        raise BVHError(f"{path}: cannot read it ({e.strerror})") from None
    try:
        return parse_bvh(text)
    except BVHError as e:
        raise BVHError(f"{path}: {e}") from None


# -- forward kinematics -------------------------------------------------------------------------


def axis_rotation(axis: str, degrees: np.ndarray) -> np.ndarray:
    """[F, 3, 3] rotations by `degrees` [F] about x, y or z (column vectors, right-handed)."""
    a = np.radians(np.asarray(degrees, np.float64))
    c, s = np.cos(a), np.sin(a)
    o, z = np.ones_like(a), np.zeros_like(a)
    rows = {
        "x": [[o, z, z], [z, c, -s], [z, s, c]],
        "y": [[c, z, s], [z, o, z], [-s, z, c]],
        "z": [[c, -s, z], [s, c, z], [z, z, o]],
    }[axis]
    return np.stack([np.stack(r, -1) for r in rows], -2)


def forward_kinematics(sk: Skeleton) -> np.ndarray:
    """World positions [F, J, 3] of every joint in every frame."""
    f = len(sk.motion)
    pos = np.zeros((f, len(sk.names), 3))
    rot = np.zeros((f, len(sk.names), 3, 3))
    col = 0
    for j, (parent, chans) in enumerate(zip(sk.parents, sk.channels)):
        local_t = np.broadcast_to(sk.offsets[j], (f, 3)).copy()
        local_r = np.broadcast_to(np.eye(3), (f, 3, 3)).copy()
        for c in chans:
            axis, kind = c[0].lower(), c[1:].lower()
            values = sk.motion[:, col]
            col += 1
            if kind == "position":  # replaces the offset on its axis
                local_t[:, "xyz".index(axis)] = values
            else:
                local_r = local_r @ axis_rotation(axis, values)
        if parent < 0:
            pos[:, j], rot[:, j] = local_t, local_r
        else:
            pos[:, j] = pos[:, parent] + np.einsum("fab,fb->fa", rot[:, parent], local_t)
            rot[:, j] = rot[:, parent] @ local_r
    return pos


# -- which joints a tracker gives ---------------------------------------------------------------


def _readings(name: str) -> list[tuple[str, int]]:
    """(tracker joint, priority) readings of one joint name."""
    parts = [p for p in re.split(r"[^0-9a-zA-Z]+", name) if p]
    out = []
    for i in range(len(parts)):  # also without leading parts: namespaces, "Bip01 L ..."
        s = "".join(parts[i:]).lower()
        s = re.sub(r"^bip0*1", "", s)
        for core, penalty in ((s, 0), (re.sub(r"\d+$", "", s), 1)):
            if not core:
                continue
            for word, kinds in CENTRAL_WORDS.items():
                if core == word:
                    out += [(k, p + penalty + i) for k, p in kinds]
            for side_word, side in SIDES.items():
                for rest in (
                    core[len(side_word) :] if core.startswith(side_word) else None,
                    core[: -len(side_word)] if core.endswith(side_word) else None,
                ):
                    if rest and rest in SIDED_WORDS:
                        out += [(f"{k}_{side}", p + penalty + i) for k, p in SIDED_WORDS[rest]]
    return out


def tracker_joints(names: list[str], parents: list[int]) -> dict[str, int]:
    """{tracker joint: joint index} for the joints of a skeleton that a tracker gives.

    Each name is read for a body-part word and a side (prefix or suffix: Left, Right, L, R,
    any case, separators and namespaces ignored); the readings are assigned best priority
    first (then the joint nearest the root), each joint and each tracker joint once. The
    thorax, where no joint is named for it, is the deepest common ancestor of the shoulders and
    the neck (or head) when that is none of the other kept joints."""
    depth = []
    for j in range(len(names)):
        d, p = 0, parents[j]
        while p >= 0:
            d, p = d + 1, parents[p]
        depth.append(d)
    candidates = sorted({(p, depth[j], j, k) for j, n in enumerate(names) for k, p in _readings(n)})
    out: dict[str, int] = {}
    taken: set[int] = set()
    for _, _, j, k in candidates:
        if k not in out and j not in taken:
            out[k] = j
            taken.add(j)
    if "thorax" not in out:
        ends = [out[k] for k in ("shoulder_l", "shoulder_r", "neck", "head") if k in out]
        if "neck" in out and "head" in out:
            ends.remove(out["head"])
        if len(ends) >= 2:
            chains = []
            for j in ends:
                chain = []
                while j >= 0:
                    chain.append(j)
                    j = parents[j]
                chains.append(chain[::-1])
            common = [c[0] for c in zip(*chains) if len(set(c)) == 1]
            if common and common[-1] not in taken:
                out["thorax"] = common[-1]
    return {k: out[k] for k in TRACKER_JOINTS if k in out}


def kept_links(parents: list[int], kept: list[int]) -> list[tuple[int, int]]:
    """Links (a, b) between positions in `kept`: each kept joint to its nearest kept ancestor."""
    where = {j: n for n, j in enumerate(kept)}
    links = []
    for n, j in enumerate(kept):
        p = parents[j]
        while p >= 0 and p not in where:
            p = parents[p]
        if p >= 0:
            links.append((min(n, where[p]), max(n, where[p])))
    return sorted(links)


# -- clips and views ----------------------------------------------------------------------------


def resample(positions: np.ndarray, frame_time: float, fps: float) -> np.ndarray:
    """[F, J, 3] at 1 / frame_time Hz -> [F', J, 3] at `fps` (linear interpolation)."""
    f = len(positions)
    src = np.arange(f) * frame_time
    n = int(math.floor((f - 1) * frame_time * fps + 1e-9)) + 1
    dst = np.arange(n) / fps
    flat = positions.reshape(f, -1)
    out = np.stack([np.interp(dst, src, flat[:, c]) for c in range(flat.shape[1])], 1)
    return out.reshape((n,) + positions.shape[1:])


def clip_starts(n_frames: int, length: int, count: int) -> list[int]:
    """Starts of `count` clips of `length` frames spread evenly over `n_frames` (one when the
    file is no longer than a clip)."""
    if n_frames <= length:
        return [0]
    return sorted({int(round(s)) for s in np.linspace(0, n_frames - length, max(count, 1))})


def up_axis(x: np.ndarray, joints: dict[str, int], up: str = "auto") -> np.ndarray:
    """Unit vector [3] of the vertical of world positions x [T, K, 3] (K in `joints` order):
    the coordinate axis along which the head (neck, thorax) lies above the pelvis (the ankles),
    or `up` given as x, y, z, -x, -y, -z; y where neither end is kept."""
    e = np.eye(3)
    if up != "auto":
        sign = -1.0 if up.startswith("-") else 1.0
        return sign * e["xyz".index(up[-1])]
    names = list(joints)
    top = next((k for k in ("head", "neck", "thorax") if k in names), None)
    low = [k for k in ("pelvis",) if k in names] or [
        k for k in ("ankle_l", "ankle_r", "hip_l", "hip_r") if k in names
    ]
    if top is None or not low:
        return e[1]
    d = (x[:, names.index(top)] - x[:, [names.index(k) for k in low]].mean(1)).mean(0)
    a = int(np.argmax(np.abs(d)))
    return np.sign(d[a]) * e[a] if d[a] else e[1]


def subject_axes(x: np.ndarray, joints: dict[str, int], up: np.ndarray, facing: str):
    """[3, 3] rows (u, v, w): u the subject's left (image x of the front view), v up, w = u x v
    toward a camera in front of it. facing 'subject': u from the left-minus-right hips and
    shoulders averaged over the clip; 'bvh' (or no such pair kept): a horizontal axis of the
    file."""
    names = list(joints)
    a = int(np.argmax(np.abs(up)))
    u = np.eye(3)[(a + 2) % 3] * np.sign(up[a])  # y up: x; z up: y
    if facing == "subject":
        d = np.zeros(3)
        for part in ("hip", "shoulder"):
            if f"{part}_l" in names and f"{part}_r" in names:
                d += (x[:, names.index(f"{part}_l")] - x[:, names.index(f"{part}_r")]).mean(0)
        d -= (d @ up) * up
        if np.linalg.norm(d) > 1e-9:
            u = d / np.linalg.norm(d)
    w = np.cross(u, up)
    return np.stack([u, up, w])


def view_images(x: np.ndarray, axes: np.ndarray) -> dict[str, np.ndarray]:
    """{view: keypoints} of world positions x [T, K, 3] through arms.camera (module doc)."""
    from arms import camera

    s = x @ axes.T  # subject coordinates: left, up, toward the front camera
    side = np.stack([-s[..., 2], s[..., 1], s[..., 0]], -1)  # seen from the subject's left
    out = {"3d": x}
    for name, pts, view in (
        ("front", s, camera.CameraView()),
        ("side", side, camera.CameraView()),
        # azimuth 180: the camera turns about -u, so it rises above the subject's front
        ("tilt30", s, camera.CameraView(tilt=30.0, azimuth=180.0, perspective=0.3)),
    ):
        centre, extent = camera.scene_frame(pts)
        out[name] = camera.project(pts, view, centre, extent)
    return out


def rigid_nonlinks(x: np.ndarray, truth: np.ndarray, cv: float) -> np.ndarray:
    """bool [K, K]: pairs that are no link and whose 3-D distance over the clip varies by a
    coefficient of variation below `cv`."""
    d = np.linalg.norm(x[:, :, None] - x[:, None, :], axis=-1)  # [T, K, K]
    mean = d.mean(0)
    ratio = np.where(mean > 0, d.std(0) / np.where(mean > 0, mean, 1.0), np.inf)
    out = (ratio < cv) & ~truth
    np.fill_diagonal(out, False)
    return out


def score(links: np.ndarray, truth: np.ndarray, exclude=None) -> dict:
    """tp, fp, fn of predicted `links` [K, K] over the pairs i < j, leaving out `exclude`
    [K, K]; the wrong pairs (all of them)."""
    k = len(truth)
    iu = np.triu_indices(k, 1)
    keep = np.ones(len(iu[0]), bool) if exclude is None else ~exclude[iu]
    pred, lab = links[iu] > 0, truth[iu]
    return {
        "tp": int((pred & lab & keep).sum()),
        "fp": int((pred & ~lab & keep).sum()),
        "fn": int((~pred & lab & keep).sum()),
        "false": [(int(i), int(j)) for i, j, p, y in zip(*iu, pred, lab) if p and not y],
        "missed": [(int(i), int(j)) for i, j, p, y in zip(*iu, pred, lab) if y and not p],
    }


def f1(tp: int, fp: int, fn: int) -> float:
    return 2 * tp / (2 * tp + fp + fn) if tp + fp + fn else 0.0


# -- the benchmark ------------------------------------------------------------------------------


def prepare_file(path, args) -> dict:
    """One file: its tracker joints, links and clips of world positions [T, K, 3]."""
    sk = read_bvh(path)
    joints = tracker_joints(sk.names, sk.parents)
    if len(joints) < 2:
        raise BVHError(
            f"{path}: {len(joints)} of its joints are ones a pose tracker gives "
            f"(names such as Hips, LeftUpLeg / LeftHip, LeftKnee, Head); nothing to score"
        )
    kept = list(joints.values())
    links = kept_links(sk.parents, kept)
    pos = resample(forward_kinematics(sk)[:, kept], sk.frame_time, args.fps)
    if len(pos) < args.min_frames:
        raise BVHError(
            f"{path}: {len(pos)} frames at {args.fps:g} Hz; the model needs {args.min_frames}"
        )
    starts = clip_starts(len(pos), args.frames, args.clips)
    clips = [pos[s : s + args.frames] for s in starts]
    return {
        "path": str(path),
        "stem": Path(path).stem,
        "joints": joints,
        "names": {k: sk.names[j] for k, j in joints.items()},
        "dropped": [n for j, n in enumerate(sk.names) if j not in set(kept)],
        "links": links,
        "starts": starts,
        "clips": clips,
        "frames_total": len(pos),
    }


def generated_people(
    n: int,
    seed: int,
    frames: int,
    fps: float,
    big_moves: float,
    still_trunk: float = 0.0,
    still_girdle: float = 0.0,
    low_thorax: float = 0.0,
    high_pelvis: float = 0.0,
) -> list[dict]:
    """`n` people of the bodies generator as `prepare_file` entries of one clip each."""
    from arms.body_episodes import BodySettings, accepted_run

    st = BodySettings(
        T=frames,
        fps=fps,
        big_moves=big_moves,
        still_trunk=still_trunk,
        still_girdle=still_girdle,
        low_thorax=low_thorax,
        high_pelvis=high_pelvis,
    )
    out = []
    for i in range(n):
        sub = ("spine", "toes")[i % 2]
        body, _ = accepted_run("human", sub, [seed, i], st)
        names = list(body.plan.keypoints)
        out.append(
            {
                "path": f"generated person {i} (seed {seed}, {sub})",
                "stem": "people",
                "joints": {k: j for j, k in enumerate(names)},
                "names": {k: k for k in names},
                "dropped": [],
                "links": [(int(a), int(b)) for a, b in body.plan.edges],
                "starts": [0],
                "clips": [body.keypoints.astype(float)],
                "frames_total": frames,
                "generated": True,
            }
        )
    return out


def run(files: list[dict], predictor, args) -> dict:
    """Every clip of every file in every view, clean and noisy: the per-clip records."""
    from structure_learning import infer_structure
    from structure_learning.data import transforms

    records = []
    for fi, fd in enumerate(files):
        k = len(fd["joints"])
        truth = np.zeros((k, k), bool)
        for a, b in fd["links"]:
            truth[a, b] = truth[b, a] = True
        link_arr = np.array(fd["links"], dtype=np.int64).reshape(-1, 2)
        for ci, x in enumerate(fd["clips"]):
            up = up_axis(x, fd["joints"], args.up)
            axes = subject_axes(x, fd["joints"], up, args.facing)
            rigid = rigid_nonlinks(x, truth, args.rigid_cv)
            images = view_images(x, axes)
            inputs, keys = [], []
            for vi, view in enumerate(VIEWS):
                img = images[view]
                inputs.append(img)
                keys.append((view, "clean"))
                if len(link_arr):
                    rng = np.random.default_rng([args.seed, fi, ci, vi])
                    scale = transforms.mean_link_length(img, link_arr)
                    inputs.append(transforms.add_noise(img, args.noise, scale, rng))
                    keys.append((view, "noisy"))
            results = infer_structure(inputs, predictor=predictor, threshold=args.threshold)
            rec = {
                "file": fi,
                "clip": ci,
                "start_frame": fd["starts"][ci],
                "frames": len(x),
                "up": up.tolist(),
                "left_axis": axes[0].tolist(),
                "rigid_nonlinks": [
                    (int(i), int(j)) for i, j in zip(*np.nonzero(np.triu(rigid, 1)))
                ],
                "views": {},
            }
            for (view, noise), res in zip(keys, results):
                p = res.probabilities  # the links are the API's: `adjacency` at the threshold
                s_all = score(res.adjacency, truth)
                s_rig = score(res.adjacency, truth, exclude=rigid)
                rec["views"].setdefault(view, {})[noise] = {
                    "all": s_all,
                    "rigid_excluded": {n: s_rig[n] for n in ("tp", "fp", "fn")},
                    "probabilities": np.round(p, 4).tolist(),
                }
            records.append(rec)
    return records


def summary(files: list[dict], records: list[dict]) -> dict:
    """The printed numbers: pooled F1 per view and noise, the wrong pairs by name."""
    many = len(files) > 1
    out: dict = {}
    for view in VIEWS:
        for noise in ("clean", "noisy"):
            suffix = "" if noise == "clean" else "_noisy"
            tot = Counter()
            tot_r = Counter()
            wrong = {"false": Counter(), "missed": Counter()}
            seen = False
            for rec in records:
                v = rec["views"].get(view, {}).get(noise)
                if v is None:
                    continue
                seen = True
                fd = files[rec["file"]]
                names = list(fd["joints"])
                rigid = {tuple(p) for p in rec["rigid_nonlinks"]}
                for n in ("tp", "fp", "fn"):
                    tot[n] += v["all"][n]
                    tot_r[n] += v["rigid_excluded"][n]
                for kind in ("false", "missed"):
                    for i, j in v["all"][kind]:
                        label = f"{names[i]}-{names[j]}" + ("*" if (i, j) in rigid else "")
                        wrong[kind][f"{fd['stem']}/{label}" if many else label] += 1
            if not seen:
                continue
            out[f"f1_{view}{suffix}"] = round(f1(tot["tp"], tot["fp"], tot["fn"]), 4)
            out[f"f1_{view}{suffix}_rigid_excluded"] = round(
                f1(tot_r["tp"], tot_r["fp"], tot_r["fn"]), 4
            )
            out[f"fp_{view}{suffix}"] = tot["fp"]
            out[f"fn_{view}{suffix}"] = tot["fn"]
            for kind in ("false", "missed"):
                items = sorted(wrong[kind].items(), key=lambda kv: (-kv[1], kv[0]))
                out[f"{kind}_{view}{suffix}"] = ",".join(f"{a}:{c}" for a, c in items) or "none"
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("files", nargs="*", help="BVH files")
    ap.add_argument("--people", type=int, default=0, help="generated people to score too")
    ap.add_argument("--people-seed", type=int, default=0, help="seed of the generated people")
    ap.add_argument("--big-moves", type=float, default=0.0, help="their share of big moves")
    ap.add_argument("--still-trunk", type=float, default=0.0, help="share with a still spine")
    ap.add_argument("--still-girdle", type=float, default=0.0, help="share, still collar bones")
    ap.add_argument("--low-thorax", type=float, default=0.0, help="share with a low thorax")
    ap.add_argument("--high-pelvis", type=float, default=0.0, help="share with a high pelvis")
    ap.add_argument("--clips", type=int, default=3, help="clips per file, spread over it")
    ap.add_argument("--frames", type=int, default=200, help="frames per clip")
    ap.add_argument("--fps", type=float, default=30.0, help="frame rate the clips are cut at")
    ap.add_argument("--noise", type=float, default=0.01, help="tracker noise / mean link")
    ap.add_argument("--rigid-cv", type=float, default=0.01, help="rigid: distance CV below")
    ap.add_argument("--model", default=None, help="model name or packaged .pt (default: shipped)")
    ap.add_argument("--threshold", type=float, default=0.5)
    ap.add_argument("--facing", choices=("subject", "bvh"), default="subject")
    ap.add_argument("--up", choices=("auto", "x", "y", "z", "-x", "-y", "-z"), default="auto")
    ap.add_argument("--seed", type=int, default=0, help="seed of the tracker noise")
    ap.add_argument("--threads", type=int, default=1, help="torch CPU threads")
    ap.add_argument("--json", default=None, help="write every number to this JSON file")
    args = ap.parse_args(argv)
    if args.clips < 1 or args.frames < 2 or args.fps <= 0 or args.noise < 0:
        print("mocap.py: --clips, --frames, --fps must be positive, --noise >= 0", file=sys.stderr)
        return 2
    if not args.files and args.people < 1:
        print("mocap.py: give BVH files or --people N (generated people)", file=sys.stderr)
        return 2
    shares = (
        args.big_moves,
        args.still_trunk,
        args.still_girdle,
        args.low_thorax,
        args.high_pelvis,
    )
    if args.people < 0 or not all(0 <= x <= 1 for x in shares):
        print(
            "mocap.py: --people must be >= 0, --big-moves, --still-trunk, --still-girdle, "
            "--low-thorax and --high-pelvis in [0, 1]",
            file=sys.stderr,
        )
        return 2

    from structure_learning.inference.packaged import ModelFileError
    from structure_learning.inference.readers import InputError

    try:
        predictor = load_model(args.model)
    except (InputError, ModelFileError, OSError) as e:
        print(f"mocap.py: {str(e).splitlines()[0]}", file=sys.stderr)
        return 2
    args.min_frames = predictor.min_frames
    try:
        files = [prepare_file(p, args) for p in args.files]
    except BVHError as e:
        print(f"mocap.py: {e}", file=sys.stderr)
        return 2
    if args.people:
        from arms.dataset import BODY_MIN_SECONDS

        if args.frames / args.fps < BODY_MIN_SECONDS:
            print(
                f"mocap.py: generated people need at least {BODY_MIN_SECONDS:g} s "
                "(--frames / --fps)",
                file=sys.stderr,
            )
            return 2
        files += generated_people(
            args.people,
            args.people_seed,
            args.frames,
            args.fps,
            args.big_moves,
            args.still_trunk,
            args.still_girdle,
            args.low_thorax,
            args.high_pelvis,
        )
    import torch

    torch.set_num_threads(args.threads)
    try:
        records = run(files, predictor, args)
    except InputError as e:
        print(f"mocap.py: {str(e).splitlines()[0]}", file=sys.stderr)
        return 2
    bvh = [fd for fd in files if not fd.get("generated")]
    lines: dict = {"model": predictor.name, "files": len(bvh), "clips": len(records)}
    if args.people:
        lines |= {"people": args.people, "people_seed": args.people_seed}
        lines |= {"people_big_moves": args.big_moves}
        if args.still_trunk or args.still_girdle:
            lines |= {"people_still_trunk": args.still_trunk}
            lines |= {"people_still_girdle": args.still_girdle}
        if args.low_thorax:
            lines |= {"people_low_thorax": args.low_thorax}
        if args.high_pelvis:
            lines |= {"people_high_pelvis": args.high_pelvis}
    for fd in bvh:
        tag = "" if len(bvh) == 1 else f".{fd['stem']}"
        names = list(fd["joints"])
        rigid = Counter()
        for rec in records:
            if files[rec["file"]] is fd:
                rigid.update(f"{names[i]}-{names[j]}" for i, j in rec["rigid_nonlinks"])
        lines[f"keypoints{tag}"] = len(names)
        lines[f"links{tag}"] = len(fd["links"])
        lines[f"clip_frames{tag}"] = ",".join(
            f"{s}+{len(c)}" for s, c in zip(fd["starts"], fd["clips"])
        )
        lines[f"joints{tag}"] = ",".join(f"{k}:{v}" for k, v in fd["names"].items())
        lines[f"missing{tag}"] = ",".join(k for k in TRACKER_JOINTS if k not in names) or "none"
        lines[f"dropped{tag}"] = ",".join(fd["dropped"]) or "none"
        lines[f"rigid_nonlinks{tag}"] = (
            ",".join(f"{p}:{c}" for p, c in sorted(rigid.items())) or "none"
        )
    lines.update(summary(files, records))
    for key, value in lines.items():
        print(f"{key}={value}")
    if args.json:
        doc = {
            "summary": lines,
            "settings": {
                k: getattr(args, k)
                for k in ("clips", "frames", "fps", "noise", "rigid_cv", "threshold", "facing")
            }
            | {"up": args.up, "seed": args.seed}
            | {"people": args.people, "people_seed": args.people_seed, "big_moves": args.big_moves}
            | {"still_trunk": args.still_trunk, "still_girdle": args.still_girdle}
            | {"low_thorax": args.low_thorax, "high_pelvis": args.high_pelvis},
            "files": [
                {
                    "path": fd["path"],
                    "keypoints": list(fd["joints"]),
                    "bvh_names": fd["names"],
                    "dropped": fd["dropped"],
                    "links": fd["links"],
                    "frames_at_fps": fd["frames_total"],
                }
                for fd in files
            ],
            "clips": records,
        }
        Path(args.json).parent.mkdir(parents=True, exist_ok=True)
        Path(args.json).write_text(json.dumps(doc, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
