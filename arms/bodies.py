"""Bodies: spatial articulated trees with the proportions of people and of four-legged animals,
and random trees between them (conf/dataset/bodies.yaml).

A `BodyPlan` is a tree of rigid segments in the body's own frame at rest (x forward, y left,
z up; every segment's frame parallel to it): a free root (the pelvis), ball and hinge joints
at the segments' origins, keypoint sites at the joints and at fixed points of end segments
(toes, head, wrists, paws). Every keypoint is linked to its parent keypoint only: two sites on
one rigid body that are not parent and child (the two hips on the pelvis) are not linked, as in
a pose tracker's skeleton. A link joins two points fixed in one segment's frame, so its length
never changes, except the trunk's pelvis-thorax link of a body whose spine keeps no keypoint
(as most trackers): it spans a ball of the back, and its length changes as the back bends
(`bending_links`), and a person's thorax-shoulder and thorax-neck links where the thorax sits
low on the chest (`lower_thorax`); the distance across a keypoint's joint changes. A person's
pelvis keypoint can sit higher above the hips (`raise_pelvis`), a rigid part of the pelvis still.

`draw_plan(family, substructure, rng, size, jitter)` draws the sizes (and, for `tree`, the
shape); `body_spec(plan)` is its MjSpec. The motion is `arms.body_motion`, the episodes
`arms.body_episodes`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from functools import cache, lru_cache

import mujoco
import numpy as np

from arms.graphs import invariant, isomorphic

#: kinds of link, in the order of their codes in a bodies file's `link_type` (attrs link_types)
BODY_LINK_TYPES = ("trunk", "leg", "arm", "head", "tail")
JOINTS = ("free", "ball", "hinge")
#: the most keypoints a random tree has (the padding of a file of trees)
TREE_MAX_KEYPOINTS = 24
#: legs of each sub-structure of the `tree` family
TREE_LEGS = {"two_legs": 2, "four_legs": 4, "six_legs": 6}
SIDES = (("l", 1.0), ("r", -1.0))
CAPSULE_RADIUS = 0.02  # of the body's size; the geoms are for pictures only


@dataclass
class Segment:
    """One rigid segment; its joint acts at its origin, `pos` in the parent's frame (m).

    role: what drives it (arms.body_motion): root, trunk, neck, tail, leg, arm, collar.
    kind: the BODY_LINK_TYPES name of the links to its keypoints.
    limb, level: the limb it belongs to (its gait phase) and the joints from the limb's root
    (0 hip or shoulder, 1 knee or elbow, ...). axis: a hinge's axis; a positive angle flexes.
    site: the keypoint at its joint (None: none kept); ends: keypoints fixed on it (toe, head);
    contacts: points that touch the ground (sites, not keypoints), e.g. a heel.
    """

    name: str
    parent: str | None
    pos: tuple[float, float, float]
    joint: str
    role: str
    kind: str
    limb: str = ""
    level: int = 0
    axis: tuple[float, float, float] = (0.0, 1.0, 0.0)
    site: str | None = None
    ends: dict[str, tuple[float, float, float]] = field(default_factory=dict)
    contacts: dict[str, tuple[float, float, float]] = field(default_factory=dict)


@dataclass
class BodyPlan:
    """A body: segments (parents first), keypoints, links and what the motion needs.

    contacts: (site, limb) of every point of a foot that can touch the ground.
    leg_length: height of the hips over the ground at rest (m), the gait's length scale.
    reach: side -> (upper arm, forearm, wrist keypoint) of an arm that can reach for targets.
    """

    family: str
    substructure: str
    segments: list[Segment]
    keypoints: list[str]
    edges: list[tuple[int, int]]
    edge_types: list[int]
    contacts: list[tuple[str, str]]
    leg_length: float
    reach: dict[str, tuple[str, str, str]] = field(default_factory=dict)

    def segment(self, name: str) -> Segment:
        return next(s for s in self.segments if s.name == name)

    def bending_links(self) -> list[int]:
        """Indices into `edges` of the links whose length changes: a joint that keeps no
        keypoint lies between their ends, away from the parent end (a back's ball)."""
        holder = {}  # keypoint -> (its segment, whether it is that segment's joint site)
        for s in self.segments:
            if s.site:
                holder[s.site] = (s, True)
            for name in s.ends:
                holder[name] = (s, False)
        out = []
        for n, (i, j) in enumerate(self.edges):
            top, at_joint = holder[self.keypoints[i]]
            seg, own = holder[self.keypoints[j]]
            x = self.segment(seg.parent) if own else seg  # the first joint below the child
            while x is not top:
                if x.joint != "free" and not (x.parent == top.name and at_joint and
                                              not any(x.pos)):  # fmt: skip
                    out.append(n)
                    break
                x = self.segment(x.parent)
        return out

    def adjacency(self) -> np.ndarray:
        k = len(self.keypoints)
        a = np.zeros((k, k), dtype=np.uint8)
        for i, j in self.edges:
            a[i, j] = a[j, i] = 1
        return a


def _graph(segments: list[Segment]) -> tuple[list[str], list[tuple[int, int]], list[int]]:
    """Keypoints (segment order: joint site, then ends), links to the parent keypoint, types."""
    keypoints: list[str] = []
    edges: list[tuple[int, int]] = []
    types: list[int] = []
    index: dict[str, int] = {}
    base: dict[str, str | None] = {}  # the keypoint at (or standing for) each segment's joint

    def add(name: str, parent: str | None, kind: str) -> None:
        index[name] = len(keypoints)
        keypoints.append(name)
        if parent is not None:
            edges.append((index[parent], index[name]))
            types.append(BODY_LINK_TYPES.index(kind))

    for s in segments:
        up = base[s.parent] if s.parent is not None else None
        if s.site:
            add(s.site, up, s.kind)
        base[s.name] = s.site or up
        for name in s.ends:
            add(name, base[s.name], s.kind)
    return keypoints, edges, types


def _plan(family, sub, segments, leg_length, reach=None) -> BodyPlan:
    kps, edges, types = _graph(segments)
    contacts = [(e, s.limb) for s in segments if s.role == "leg" for e in s.ends]
    contacts += [(c, s.limb) for s in segments for c in s.contacts]
    return BodyPlan(family, sub, segments, kps, edges, types, contacts, leg_length, reach or {})


def _down(length: float, pitch: float) -> tuple[float, float, float]:
    """A vector of `length` pointing down, turned forward (toward +x) by `pitch` rad."""
    return (length * math.sin(pitch), 0.0, -length * math.cos(pitch))


def _back(length: float, droop: float) -> tuple[float, float, float]:
    """A vector of `length` pointing backward (-x), `droop` rad below the horizontal."""
    return (-length * math.cos(droop), 0.0, -length * math.sin(droop))


def _pitched(v, angle: float) -> tuple[float, float, float]:
    """`v` turned by `angle` rad about y (in the x-z plane; + turns x toward -z)."""
    c, s = math.cos(angle), math.sin(angle)
    return (c * v[0] + s * v[2], v[1], -s * v[0] + c * v[2])


def _bend_axis(pitch: float, parent_pitch: float) -> tuple[float, float, float]:
    """The hinge axis about which a positive angle bends a zig-zag leg further (folds it)."""
    # turning about +y swings a downward segment backward (its pitch falls)
    return (0.0, 1.0, 0.0) if pitch <= parent_pitch else (0.0, -1.0, 0.0)


# --------------------------------------------------------------------------------------------
# people


def _human(rng: np.random.Generator, sub: str, size, jitter: float) -> BodyPlan:
    """A person of height uniform in `size` (m); segment lengths are fractions of the height
    (Winter's anthropometric table), each times 1 +- `jitter`, the same on both sides.

    spine: 17 keypoints (pelvis, spine, thorax, neck, head; hips, knees, ankles; shoulders,
    elbows, wrists), balls at the spine and thorax; toes: 18 (no spine keypoint: the lumbar ball
    keeps none, so the pelvis-thorax link bends with it; ankles are hinges and the toes
    keypoints).

    Skeletons put their trunk keypoints differently (a pose tracker's pelvis between the hip
    joints, a motion-capture root above and behind them; a thorax at the shoulders' height or
    below it), so the pelvis keypoint lies 0-7.5 % of the height above the hips and 0-3.5 %
    behind them, and the shoulders 3 % below to 7 % above the thorax. The thorax is the hub of
    the shoulder girdle and the neck: each collar bone and the lower neck turn on a ball there
    (no keypoint of their own), so the shoulders and the neck move against the chest and each
    other while staying at fixed distances from the thorax."""
    H = rng.uniform(*size)

    def part(fraction: float) -> float:
        return fraction * H * (1.0 + rng.uniform(-jitter, jitter))

    thigh, shank, ankle_h = part(0.245), part(0.246), part(0.039)
    toe, heel = part(0.11), part(0.035)
    hip_w = part(0.05)
    hip_drop, hip_fwd = rng.uniform(0.0, 0.075) * H, rng.uniform(0.0, 0.035) * H
    torso, shoulder_w, shoulder_rise = part(0.28), part(0.12), rng.uniform(-0.03, 0.07) * H
    neck, head = part(0.06), part(0.1)
    upper, fore = part(0.186), part(0.146)
    spine_at = rng.uniform(0.35, 0.5)  # of the torso, pelvis to spine joint
    # the lumbar curve: the spine joint lies behind the pelvis-thorax line (bent 0.15-0.3 rad)
    lordosis = rng.uniform(0.035, 0.07) * torso
    segs = [Segment("pelvis", None, (0.0, 0.0, 0.0), "free", "root", "trunk", site="pelvis")]
    for side, y in SIDES:
        segs.append(
            Segment(f"thigh_{side}", "pelvis", (hip_fwd, y * hip_w, -hip_drop), "ball", "leg",
                    "leg", limb=side, site=f"hip_{side}")
        )  # fmt: skip
        shin = Segment(f"shin_{side}", f"thigh_{side}", (0.0, 0.0, -thigh), "hinge", "leg",
                       "leg", limb=side, level=1, site=f"knee_{side}")  # fmt: skip
        segs.append(shin)
        if sub == "toes":
            segs.append(
                Segment(f"foot_{side}", f"shin_{side}", (0.0, 0.0, -shank), "hinge", "leg",
                        "leg", limb=side, level=2, site=f"ankle_{side}",
                        ends={f"toe_{side}": (toe, 0.0, -ankle_h)},
                        contacts={f"heel_{side}": (-heel, 0.0, -ankle_h)})
            )  # fmt: skip
        else:  # the ankle ends the shin; the sole below it touches the ground
            shin.ends = {f"ankle_{side}": (0.0, 0.0, -shank)}
            shin.contacts = {f"sole_{side}": (0.0, 0.0, -shank - ankle_h)}
    # the spine bends at a lumbar ball; `toes` keeps no keypoint there, as most trackers
    # do not, so its pelvis-thorax link spans that joint and its length changes as it bends
    segs.append(Segment("abdomen", "pelvis", (-lordosis, 0.0, spine_at * torso), "ball",
                        "trunk", "trunk", site=None if sub == "toes" else "spine"))  # fmt: skip
    segs.append(Segment("chest", "abdomen", (lordosis, 0.0, (1 - spine_at) * torso), "ball",
                        "trunk", "trunk", site="thorax", level=1))  # fmt: skip
    segs.append(Segment("lower_neck", "chest", (0.0, 0.0, 0.0), "ball", "neck", "head"))
    segs.append(Segment("head", "lower_neck", (0.0, 0.0, neck), "ball", "neck", "head", level=1,
                        site="neck", ends={"head": (0.15 * head, 0.0, head)}))  # fmt: skip
    for side, y in SIDES:
        segs.append(Segment(f"collar_{side}", "chest", (0.0, 0.0, 0.0), "ball", "collar", "arm",
                            limb=side))  # fmt: skip
        segs.append(
            Segment(f"upper_{side}", f"collar_{side}", (0.0, y * shoulder_w, shoulder_rise),
                    "ball", "arm", "arm", limb=side, site=f"shoulder_{side}")
        )  # fmt: skip
        segs.append(
            Segment(f"fore_{side}", f"upper_{side}", (0.0, 0.0, -upper), "hinge", "arm", "arm",
                    limb=side, level=1, axis=(0.0, -1.0, 0.0), site=f"elbow_{side}",
                    ends={f"wrist_{side}": (0.0, 0.0, -fore)})
        )  # fmt: skip
    reach = {s: (f"upper_{s}", f"fore_{s}", f"wrist_{s}") for s, _ in SIDES}
    return _plan("human", sub, segs, hip_drop + thigh + shank + ankle_h, reach)


#: the share of the abdomen-to-thorax offset by which `lower_thorax` lowers the thorax
LOW_THORAX = (0.2, 0.6)


def lower_thorax(plan: BodyPlan, share: float) -> BodyPlan:
    """The same person with the thorax keypoint placed lower on the chest, as skeletons that
    put it at the middle of the chest do (a motion-capture chest joint a hand below the
    shoulders): the chest's ball, and the thorax keypoint at it, go down by `share` of its
    height above the spine's ball, and the collar bones and the lower neck turn on balls that
    far above it, so that at rest every other keypoint stays where it was. The thorax-shoulder
    and thorax-neck links then span those balls, and their lengths change as the girdle and
    the neck turn (`BodyPlan.bending_links`), as in a skeleton whose clavicle and lower-neck
    joints keep no keypoint. A plan that is not a person's is returned unchanged."""
    if plan.family != "human":
        return plan
    if not 0.0 < share < 1.0:
        raise ValueError(f"share={share}: use a fraction in (0, 1)")
    chest = plan.segment("chest")
    drop = share * chest.pos[2]
    segs = []
    for s in plan.segments:
        if s.name == "chest":
            s = replace(s, pos=(s.pos[0], s.pos[1], s.pos[2] - drop))
        elif s.parent == "chest":  # the lower neck and the collar bones
            s = replace(s, pos=(s.pos[0], s.pos[1], s.pos[2] + drop))
        segs.append(s)
    return _plan(plan.family, plan.substructure, segs, plan.leg_length, plan.reach)


#: the pelvis keypoint's height above the hip joints, as a share of the thigh's length, where
#: `raise_pelvis` raises it
HIGH_PELVIS = (0.3, 0.5)


def raise_pelvis(plan: BodyPlan, share: float) -> BodyPlan:
    """The same person with the pelvis keypoint placed higher above the hip joints, as
    skeletons whose root sits in the pelvis above them do (a motion-capture root, at or above
    the top of `_human`'s 0-7.5 % of the height): the root, and the pelvis keypoint at it, go up to `share` of the
    thigh's length above the hips (where they lie lower), and the hips and the lumbar ball go
    down by as much in the root's frame, so that at rest every other keypoint stays where it
    was and the trunk turns about the higher point. A plan that is not a person's is returned
    unchanged."""
    if plan.family != "human":
        return plan
    if not 0.0 < share < 1.0:
        raise ValueError(f"share={share}: use a fraction in (0, 1)")
    thigh = -plan.segment("shin_l").pos[2]  # the knee below the hip
    below = -plan.segment("thigh_l").pos[2]  # the hips below the root
    rise = max(share * thigh - below, 0.0)
    segs = []
    for s in plan.segments:
        if s.parent == "pelvis":  # the thighs and the abdomen
            s = replace(s, pos=(s.pos[0], s.pos[1], s.pos[2] - rise))
        segs.append(s)
    return _plan(plan.family, plan.substructure, segs, plan.leg_length, plan.reach)


# --------------------------------------------------------------------------------------------
# four-legged animals


def _quadruped(rng: np.random.Generator, sub: str, size, jitter: float) -> BodyPlan:
    """A four-legged animal of shoulder height uniform in `size` (m), cat to horse: pelvis,
    thorax (at the withers; the back bends at a ball between them that keeps no keypoint), neck
    and head; each leg hip/shoulder (ball),
    knee/elbow, ankle/wrist (hinges) and paw, bent in a zig-zag at rest; `tail`: a tail of two
    ball-jointed segments (3 keypoints more). Lengths are fractions of the height, each times
    1 +- `jitter`; the front legs hang so that all four paws stand on one level."""
    Hs = rng.uniform(*size)

    def part(fraction: float) -> float:
        return fraction * Hs * (1.0 + rng.uniform(-jitter, jitter))

    trunk, half_w = part(1.1), part(0.12)
    hip_drop = part(0.1)
    hind = [(part(0.36), rng.uniform(0.35, 0.6)), (part(0.36), -rng.uniform(0.6, 0.9)),
            (part(0.25), rng.uniform(0.1, 0.3))]  # fmt: skip
    front = [(part(0.3), -rng.uniform(0.3, 0.55)), (part(0.33), rng.uniform(0.0, 0.15)),
             (part(0.14), rng.uniform(0.05, 0.2))]  # fmt: skip
    hind_h = hip_drop + sum(length * math.cos(p) for length, p in hind)
    front_v = sum(length * math.cos(p) for length, p in front)
    shoulder_drop = max(hind_h - front_v, 0.05 * Hs)
    front = [(length * (hind_h - shoulder_drop) / front_v, p) for length, p in front]
    neck_len, neck_up = part(0.45), rng.uniform(0.5, 1.0)
    segs = [Segment("pelvis", None, (0.0, 0.0, 0.0), "free", "root", "trunk", site="pelvis")]
    names = {"h": ("hip", "knee", "ankle", "hind_paw"), "f": ("shoulder", "elbow", "wrist",
                                                               "front_paw")}  # fmt: skip

    def leg(end: str, parent: str, pos, lengths) -> None:
        for side, y in SIDES:
            limb = f"{side}{end}"
            prev, pitch0 = parent, None
            at = (pos[0], y * pos[1], pos[2])
            for k, (length, pitch) in enumerate(lengths):
                name = f"{names[end][0]}{k}_{side}"
                axis = (0.0, 1.0, 0.0) if pitch0 is None else _bend_axis(pitch, pitch0)
                segs.append(
                    Segment(name, prev, at, "ball" if k == 0 else "hinge", "leg", "leg",
                            limb=limb, level=k, axis=axis, site=f"{names[end][k]}_{side}")
                )  # fmt: skip
                prev, pitch0, at = name, pitch, _down(length, pitch)
            segs[-1].ends = {f"{names[end][3]}_{side}": at}

    leg("h", "pelvis", (0.0, half_w, -hip_drop), hind)
    # the back bends at a ball between the pelvis and the withers (no keypoint of its own), so
    # the pelvis-thorax link's length changes as it bends
    back = rng.uniform(0.4, 0.6) * trunk
    segs.append(Segment("back", "pelvis", (back, 0.0, 0.0), "ball", "trunk", "trunk"))
    segs.append(Segment("chest", "back", (trunk - back, 0.0, 0.0), "ball", "trunk", "trunk",
                        level=1, site="thorax"))  # fmt: skip
    leg("f", "chest", (0.04 * trunk, half_w, -shoulder_drop), front)
    segs.append(
        Segment("head", "chest", (0.1 * trunk, 0.0, 0.05 * Hs), "ball", "neck", "head",
                site="neck", ends={"head": (neck_len * math.cos(neck_up), 0.0,
                                            neck_len * math.sin(neck_up))})
    )  # fmt: skip
    if sub == "tail":
        droop = rng.uniform(0.3, 1.0)
        curl = droop + rng.uniform(0.25, 0.6)  # a tail hangs lower toward its tip
        t1, t2 = part(0.3), part(0.3)
        segs.append(Segment("tail1", "pelvis", (-0.06 * trunk, 0.0, 0.02 * Hs), "ball", "tail",
                            "tail", site="tail_base"))  # fmt: skip
        segs.append(Segment("tail2", "tail1", _back(t1, droop), "ball", "tail", "tail", level=1,
                            site="tail_mid", ends={"tail_tip": _back(t2, curl)}))  # fmt: skip
    return _plan("quadruped", sub, segs, hind_h)


# --------------------------------------------------------------------------------------------
# random trees between them


def _tree(rng: np.random.Generator, sub: str, size, jitter: float) -> BodyPlan:
    """A random body: a trunk of 1-3 ball joints, 2, 4 or 6 legs (by `sub`) of 2-3 segments in
    pairs, and perhaps arms, a head chain and a tail, at most TREE_MAX_KEYPOINTS keypoints;
    leg length uniform in `size` (m); every length is drawn at random (`jitter`, the
    proportions of people and animals, has no part here). A draw whose graph is that of a
    person or a four-legged animal is drawn again, so `tree` never holds another family's
    graph."""
    for _ in range(100):
        plan = _tree_draw(rng, sub, size)
        adj = plan.adjacency()
        key = invariant(adj)
        if not any(key == k and isomorphic(adj, g) for k, g in _named_graphs()):
            return plan
    raise RuntimeError("no random tree unlike the named bodies in 100 draws")


def _zigzag(rng: np.random.Generator, n: int, total: float, first: tuple[float, float]):
    """(length, pitch) of `n` segments of a limb, `total` long, bent alternately."""
    frac = rng.dirichlet(np.ones(n)) * 0.5 + 0.5 / n
    pitch = [rng.uniform(*first)]
    sign = 1.0 if rng.random() < 0.5 else -1.0
    for _ in range(n - 1):
        pitch.append(float(np.clip(pitch[-1] - sign * rng.uniform(0.3, 1.0), -1.1, 1.1)))
        sign = -sign
    return [(float(total * f), p) for f, p in zip(frac, pitch)]


def _tree_draw(rng: np.random.Generator, sub: str, size) -> BodyPlan:
    L = rng.uniform(*size)
    pairs = TREE_LEGS[sub] // 2
    upright = pairs == 1  # two legs: the trunk stands up, as a person's
    n_t = int(rng.integers(1, 4))
    lengths = L * rng.uniform(0.5, 1.3) * (rng.dirichlet(np.ones(n_t)) * 0.6 + 0.4 / n_t)
    tilt = rng.uniform(-0.15, 0.25) if upright else rng.uniform(-0.1, 0.25)
    direction = (
        np.array([math.sin(tilt), 0.0, math.cos(tilt)])
        if upright
        else np.array([math.cos(tilt), 0.0, math.sin(tilt)])
    )
    segs = [Segment("t0", None, (0.0, 0.0, 0.0), "free", "root", "trunk", site="t0")]
    # a trunk bent a little at each joint (a straight one would hide its joints' turns)
    bends = rng.uniform(0.15, 0.35, size=n_t) * np.where(rng.random(n_t) < 0.5, -1.0, 1.0)
    vecs = [_pitched(direction * lengths[i], bends[i]) for i in range(n_t)]
    for i in range(1, n_t + 1):
        segs.append(Segment(f"t{i}", f"t{i - 1}", vecs[i - 1], "ball", "trunk", "trunk",
                            level=i - 1, site=f"t{i}"))  # fmt: skip
    at = np.vstack([np.zeros(3), np.cumsum(np.asarray(vecs), axis=0)])
    half_w = L * rng.uniform(0.12, 0.3)
    drop = L * rng.uniform(0.02, 0.1)
    # leg pairs along the trunk (two on one segment stand apart along it)
    where = [0] if upright else [0, n_t] if pairs == 2 else [0, (n_t + 1) // 2, n_t]
    shift = [0.0] * pairs
    for j in range(1, pairs):
        if where[j] == where[j - 1]:
            shift[j - 1], shift[j] = -0.2 * L, 0.2 * L
    legs, balls = [], []
    n_kp = n_t + 1
    for j in range(pairs):
        n = 2 if sub == "six_legs" and rng.random() < 0.7 else int(rng.integers(2, 4))
        # three segments only where the pairs still to come fit with two each
        if n_kp + 2 * (n + 1) + 6 * (pairs - j - 1) > TREE_MAX_KEYPOINTS:
            n = 2
        n_kp += 2 * (n + 1)
        legs.append(_zigzag(rng, n, L * rng.uniform(0.8, 1.2), (-0.5, 0.5)))
        balls.append(_joints(rng, n))
    # every pair's feet on one level at rest: legs from higher on the trunk are longer
    hip_z = [at[where[j], 2] - drop for j in range(pairs)]
    vert = [sum(length * math.cos(p) for length, p in leg) for leg in legs]
    ground = min(z - v for z, v in zip(hip_z, vert))
    for j, leg in enumerate(legs):
        k = (hip_z[j] - ground) / vert[j]
        for side, y in SIDES:
            segs += _chain(f"leg{j}{side}", f"t{where[j]}", (shift[j], y * half_w, -drop),
                           [(length * k, p) for length, p in leg], balls[j], "leg", "leg",
                           f"{j}{side}", f"foot{j}{side}")  # fmt: skip
    top = f"t{n_t}"
    extras = ["arms", "head", "tail"]
    rng.shuffle(extras)
    for extra in extras:
        if extra == "arms" and rng.random() < (0.7 if upright else 0.3):
            n = int(rng.integers(2, 4))
            if n_kp + 2 * (n + 1) <= TREE_MAX_KEYPOINTS:
                first = (-0.2, 0.3) if upright else (0.3, 1.2)
                arm = _zigzag(rng, n, L * rng.uniform(0.5, 1.0), first)
                arm_balls = _joints(rng, n)
                w = L * rng.uniform(0.15, 0.35)
                for side, y in SIDES:
                    segs += _chain(f"arm{side}", top, (0.0, y * w, -0.05 * L), arm, arm_balls,
                                   "arm", "arm", side, f"hand{side}")  # fmt: skip
                n_kp += 2 * (n + 1)
        elif extra == "head" and rng.random() < 0.85:
            n = int(rng.integers(1, 3))
            if n_kp + n + 1 <= TREE_MAX_KEYPOINTS:
                up = rng.uniform(1.2, 1.5) if upright else rng.uniform(0.3, 1.0)
                step = L * rng.uniform(0.15, 0.35)
                vec = (step * math.cos(up), 0.0, step * math.sin(up))
                # off the trunk's axis: above its front end, or in front of its top
                off = rng.uniform(0.2, 0.5) if upright else -rng.uniform(0.4, 0.9)
                pos = _pitched(direction * L * rng.uniform(0.1, 0.3), off)
                segs += _curved(rng, "neck", top, pos, vec, n, "neck", "head", "head")
                n_kp += n + 1
        elif extra == "tail" and rng.random() < 0.5:
            n = int(rng.integers(1, 4))
            if n_kp + n + 1 <= TREE_MAX_KEYPOINTS:
                droop = rng.uniform(0.8, 1.3) if upright else rng.uniform(0.2, 1.0)
                step = L * rng.uniform(0.15, 0.35)
                vec = (-step * math.cos(droop), 0.0, -step * math.sin(droop))
                pos = tuple(-direction * L * rng.uniform(0.05, 0.15))
                segs += _curved(rng, "tail", "t0", pos, vec, n, "tail", "tail", "tail_tip")
                n_kp += n + 1
    return _plan("tree", sub, segs, float(np.mean([z - ground for z in hip_z])))


def _joints(rng: np.random.Generator, n: int) -> list[bool]:
    """Which of a limb's `n` joints are balls: the first, and each other with probability 1/4."""
    return [True] + [bool(rng.random() < 0.25) for _ in range(n - 1)]


def _chain(prefix, parent, pos, lengths, balls, role, kind, limb, end) -> list[Segment]:
    """A limb: balls where `balls` says, else hinges that fold its zig-zag further."""
    segs, at, pitch0 = [], pos, None
    for k, ((length, pitch), ball) in enumerate(zip(lengths, balls)):
        name = f"{prefix}_{k}"
        segs.append(
            Segment(name, parent if k == 0 else segs[-1].name, tuple(at),
                    "ball" if ball else "hinge", role, kind, limb=limb, level=k,
                    axis=(0.0, 1.0, 0.0) if pitch0 is None else _bend_axis(pitch, pitch0),
                    site=name)
        )  # fmt: skip
        at, pitch0 = _down(length, pitch), pitch
    segs[-1].ends = {end: at}
    return segs


def _curved(rng, prefix, parent, pos, vec, n, role, kind, end) -> list[Segment]:
    """A chain of `n` ball-jointed segments (a neck, a tail): the first along `vec`, each next
    one turned 0.2-0.5 rad further the same way, so the chain curves."""
    segs, sign, at = [], 1.0 if rng.random() < 0.5 else -1.0, pos
    for k in range(n):
        name = f"{prefix}_{k}"
        segs.append(Segment(name, parent if k == 0 else segs[-1].name, tuple(at), "ball", role,
                            kind, level=k, site=name))  # fmt: skip
        at = vec
        vec = _pitched(vec, sign * rng.uniform(0.2, 0.5))
    segs[-1].ends = {end: at}
    return segs


# --------------------------------------------------------------------------------------------
# registry


@dataclass(frozen=True)
class BodyFamily:
    """A family of bodies and its sub-structures (graph variants)."""

    name: str
    substructures: tuple[str, ...]
    draw: object  # (rng, substructure, size, jitter) -> BodyPlan

    def n_keypoints(self, sub: str) -> int:
        """Keypoints of `sub` (random trees: the most they have)."""
        if self.name == "tree":
            return TREE_MAX_KEYPOINTS
        return len(_named_plan(self.name, sub).keypoints)


BODY_FAMILIES: dict[str, BodyFamily] = {
    "human": BodyFamily("human", ("spine", "toes"), _human),
    "quadruped": BodyFamily("quadruped", ("tailless", "tail"), _quadruped),
    "tree": BodyFamily("tree", tuple(TREE_LEGS), _tree),
}
#: sizes (m) by default: a person's height, an animal's shoulder height, a tree's leg length
DEFAULT_SIZES = {"human": (1.5, 1.95), "quadruped": (0.3, 1.5), "tree": (0.3, 1.2)}


@cache
def _named_plan(family: str, sub: str) -> BodyPlan:
    """A plan of a person or an animal (its graph does not depend on its sizes)."""
    return BODY_FAMILIES[family].draw(np.random.default_rng(0), sub, DEFAULT_SIZES[family], 0.1)


@lru_cache(maxsize=1)
def _named_graphs() -> tuple[tuple[tuple, np.ndarray], ...]:
    """(invariant, adjacency) of every graph of a person or an animal."""
    graphs = [
        _named_plan(f, s).adjacency()
        for f in ("human", "quadruped")
        for s in BODY_FAMILIES[f].substructures
    ]
    return tuple((invariant(g), g) for g in graphs)


def draw_plan(
    family: str, sub: str, rng: np.random.Generator, size: tuple[float, float], jitter: float
) -> BodyPlan:
    """A body of `family` and sub-structure `sub`, its sizes (and a tree's shape) from `rng`."""
    fam = BODY_FAMILIES[family]
    if sub not in fam.substructures:
        raise KeyError(f"body family {family} has no sub-structure '{sub}'")
    return fam.draw(rng, sub, size, jitter)


# --------------------------------------------------------------------------------------------
# MuJoCo


def body_spec(plan: BodyPlan) -> mujoco.MjSpec:
    """The MjSpec of a body: a free joint at the root, ball and hinge joints, a site per
    keypoint and contact point, capsules from each joint to its children and ends."""
    spec = mujoco.MjSpec()
    spec.compiler.degree = False
    scale = plan.leg_length
    bodies: dict[str, mujoco.MjsBody] = {}
    children: dict[str, list[tuple[float, float, float]]] = {s.name: [] for s in plan.segments}
    for s in plan.segments:
        if s.parent is not None:
            children[s.parent].append(s.pos)
    for s in plan.segments:
        parent = spec.worldbody if s.parent is None else bodies[s.parent]
        body = parent.add_body(name=s.name, pos=list(s.pos))
        bodies[s.name] = body
        if s.joint == "free":
            body.add_joint(name=s.name, type=mujoco.mjtJoint.mjJNT_FREE)
        elif s.joint == "ball":
            body.add_joint(name=s.name, type=mujoco.mjtJoint.mjJNT_BALL)
        else:
            body.add_joint(name=s.name, type=mujoco.mjtJoint.mjJNT_HINGE, axis=list(s.axis))
        # inertia given, not computed from geoms: kinematics only
        body.explicitinertial = True
        body.mass = 1.0
        body.inertia = [0.01, 0.01, 0.01]
        for k, p in enumerate(children[s.name] + list(s.ends.values()), start=1):
            if math.dist(p, (0.0, 0.0, 0.0)) > 1e-9:
                body.add_geom(
                    name=f"{s.name}_g{k}",
                    type=mujoco.mjtGeom.mjGEOM_CAPSULE,
                    fromto=[0.0, 0.0, 0.0, *p],
                    size=[CAPSULE_RADIUS * scale, 0.0, 0.0],
                    contype=0,
                    conaffinity=0,
                )
        if s.site:
            body.add_site(name=s.site, pos=[0.0, 0.0, 0.0])
        for name, p in {**s.ends, **s.contacts}.items():
            body.add_site(name=name, pos=list(p))
    return spec
