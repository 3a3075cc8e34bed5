"""Motion of a body (`arms.bodies` plans): a periodic gait at the joints, a trunk that twists,
a head that looks about, a tail that wags, a hand that reaches for targets (inverse
kinematics), and a root that turns; the root's path over the ground follows from the feet
(`arms.body_episodes`).

Signals run in seconds at the generator's frame rate; the gait frequency (Hz) comes from the
leg length (a Froude number: small animals step faster). Every leg swings with its own phase
(a person's legs half a cycle apart, the arms against them; an animal's legs in a walk, trot,
pace or bound), a knee flexes while its foot swings forward. A ball joint turns by three
angles about its segment's y (pitch), x (roll) and z (yaw) axes, in that order; a hinge by one
angle, positive flexing. Quaternions are MuJoCo's (w, x, y, z).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from arms.bodies import SIDES, BodyPlan

G = 9.81
#: gait frequency times 2 pi sqrt(leg length / g), uniform
GAIT_SPEED = (1.3, 2.0)
#: phase of each leg (cycles) in the gaits of four-legged animals: left/right, hind/front
QUADRUPED_GAITS = {
    "walk": {"lh": 0.0, "lf": 0.25, "rh": 0.5, "rf": 0.75},
    "trot": {"lh": 0.0, "rf": 0.0, "rh": 0.5, "lf": 0.5},
    "pace": {"lh": 0.0, "lf": 0.0, "rh": 0.5, "rf": 0.5},
    "bound": {"lh": 0.0, "rh": 0.05, "lf": 0.5, "rf": 0.55},
}
#: hip swing amplitude (rad) and knee-like flexion (offset, amplitude) by family
SWING = {"human": (0.25, 0.45), "quadruped": (0.2, 0.4), "tree": (0.2, 0.45)}
FLEX = {
    "human": ((0.05, 0.2), (0.6, 1.0)),
    "quadruped": ((0.0, 0.1), (0.3, 0.6)),
    "tree": ((0.0, 0.15), (0.3, 0.8)),
}
#: big moves (`draw_motion`'s `big_moves`), poses a person's limbs pass through beside the
#: gait (knees lifted, arms raised forward or sideways, the trunk bowed: hopping, dancing,
#: exercise): the ranges (rad) of a hip's or shoulder's flexion and abduction, of the trunk's
#: forward bend at each of its balls, and of the extra bend of knee (times the hip's flexion)
#: and elbow (rad)
BIG_MOVES = {"leg": ((-0.2, 1.6), (0.0, 0.6)), "arm": ((-0.5, 2.6), (0.0, 2.2))}
BIG_BOW = (-0.1, 0.4)
BIG_BEND = {"leg": (0.6, 1.4), "arm": (0.0, 1.4)}
#: the most a knee or elbow bends with big moves (rad)
MAX_BEND = 2.4
#: the elbow's preferred direction in a reaching arm (chest frame, y toward the arm's side)
ELBOW_OUT = np.array([-0.2, 0.5, -1.0])


@dataclass
class BodyMotion:
    """Joint signals of one episode.

    angles: segment -> hinge angle [T] or ball quaternion [T, 4]; root_quat [T, 4] and yaw [T]
    of the root; stance: leg -> [T] whether it stands (its hip swings backward); reach: (side,
    targets [T, 3] of the wrist from the shoulder in the frame of the body that carries the
    arm), or None.
    """

    angles: dict[str, np.ndarray]
    root_quat: np.ndarray
    yaw: np.ndarray
    stance: dict[str, np.ndarray]
    gait_hz: float
    gait: str
    reach: tuple[str, np.ndarray] | None = None
    #: segments held at one pose by design (a shoulder girdle or a trunk that keeps still), which the
    #: generator's least joint range does not ask to turn
    still: tuple[str, ...] = ()
    #: whether the limbs pass through big poses beside the gait (`draw_motion`'s `big_moves`)
    big: bool = False


# --------------------------------------------------------------------------------------------
# rotations


def quat_axis(axis, angle: np.ndarray) -> np.ndarray:
    """Quaternions [T, 4] of turns by `angle` [T] about the unit `axis` [3]."""
    half = 0.5 * np.asarray(angle, dtype=float)
    return np.column_stack([np.cos(half), np.sin(half)[:, None] * np.asarray(axis, float)[None]])


def quat_mul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hamilton products a b of quaternions [T, 4] (b acts first)."""
    w1, x1, y1, z1 = a.T
    w2, x2, y2, z2 = b.T
    return np.column_stack(
        [
            w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2,
            w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
            w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2,
            w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2,
        ]
    )


def ball(pitch: np.ndarray, roll: np.ndarray, yaw: np.ndarray) -> np.ndarray:
    """Quaternions [T, 4] of R_y(pitch) R_x(roll) R_z(yaw)."""
    q = quat_mul(quat_axis((0, 1, 0), pitch), quat_axis((1, 0, 0), roll))
    return quat_mul(q, quat_axis((0, 0, 1), yaw))


def quat_from_matrix(R: np.ndarray) -> np.ndarray:
    """Unit quaternions [T, 4] (w >= 0) of rotation matrices [T, 3, 3]."""
    tr = np.trace(R, axis1=1, axis2=2)
    cand = np.stack(
        [
            np.stack([1 + tr, R[:, 2, 1] - R[:, 1, 2], R[:, 0, 2] - R[:, 2, 0],
                      R[:, 1, 0] - R[:, 0, 1]], axis=1),
            np.stack([R[:, 2, 1] - R[:, 1, 2], 1 + 2 * R[:, 0, 0] - tr, R[:, 0, 1] + R[:, 1, 0],
                      R[:, 0, 2] + R[:, 2, 0]], axis=1),
            np.stack([R[:, 0, 2] - R[:, 2, 0], R[:, 0, 1] + R[:, 1, 0], 1 + 2 * R[:, 1, 1] - tr,
                      R[:, 1, 2] + R[:, 2, 1]], axis=1),
            np.stack([R[:, 1, 0] - R[:, 0, 1], R[:, 0, 2] + R[:, 2, 0], R[:, 1, 2] + R[:, 2, 1],
                      1 + 2 * R[:, 2, 2] - tr], axis=1),
        ],
        axis=1,
    )  # fmt: skip
    # each row is 4 q_k q; the one with the largest diagonal term is the best conditioned
    diag = np.stack([1 + tr, 1 + 2 * R[:, 0, 0] - tr, 1 + 2 * R[:, 1, 1] - tr,
                     1 + 2 * R[:, 2, 2] - tr], axis=1)  # fmt: skip
    q = cand[np.arange(len(R)), np.argmax(diag, axis=1)]
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    return q * np.where(q[:, :1] < 0, -1.0, 1.0)


def quat_angle(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Angles (rad) of the turns between quaternions a and b [..., 4]."""
    dot = np.abs((a * b).sum(axis=-1))
    return 2.0 * np.arccos(np.clip(dot, 0.0, 1.0))


def ball_range(q: np.ndarray) -> float:
    """How far a ball joint turns over an episode: the largest angle between two of its
    orientations [T, 4] (found by two sweeps: the farthest from the first, then from it)."""
    far = q[int(np.argmax(quat_angle(q, q[0])))]
    return float(quat_angle(q, far).max())


# --------------------------------------------------------------------------------------------
# reaching


def reach_ik(targets: np.ndarray, upper: float, fore: float, side: float):
    """Shoulder quaternions [T, 4] and elbow angles [T] that put the wrist of a two-segment arm
    (rest: hanging along -z, elbow hinge about -y) at `targets` [T, 3] from the shoulder.

    The elbow lies where both segments meet (law of cosines), turned about the shoulder-wrist
    line toward ELBOW_OUT (out to the arm's `side` and down), so the solution is unique."""
    dist = np.linalg.norm(targets, axis=1, keepdims=True)
    dh = targets / dist
    along = (dist**2 + upper**2 - fore**2) / (2 * dist)
    radius = np.sqrt(np.clip(upper**2 - along**2, 0.0, None))
    pref = ELBOW_OUT * np.array([1.0, side, 1.0])
    n = pref - (dh @ pref)[:, None] * dh
    # where the target lies along the preferred direction, the elbow goes backward instead
    fallback = np.array([-1.0, 0.0, 0.0]) - dh[:, :1] * dh
    n = np.where(np.linalg.norm(n, axis=1, keepdims=True) < 1e-3, fallback, n)
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    elbow = along * dh + radius * n
    u = elbow / upper
    v = (targets - elbow) / fore
    w = np.cross(u, v)
    w /= np.linalg.norm(w, axis=1, keepdims=True)
    angle = np.arccos(np.clip((u * v).sum(axis=1), -1.0, 1.0))
    rest = np.array([[0.0, 0.0, -1.0], [0.0, -1.0, 0.0], [-1.0, 0.0, 0.0]]).T  # r, a, r x a
    R = np.stack([u, w, np.cross(u, w)], axis=2) @ rest.T
    return quat_from_matrix(R), angle


def keyframes(rng: np.random.Generator, T: int, way: np.ndarray) -> np.ndarray:
    """A path [T, D] through the poses `way` [n, D] in turn: knots at random times, each move
    minimum-jerk after a pause of 0-40 % of its span at the pose before."""
    n = len(way)
    knots = np.r_[0.0, np.cumsum(rng.dirichlet(np.ones(n - 1)))] * (T - 1)
    hold = rng.uniform(0.0, 0.4, size=n - 1)
    t = np.arange(T, dtype=float)
    path = np.empty((T, way.shape[1]))
    for k in range(n - 1):
        a, b = knots[k], knots[k + 1]
        start = a + hold[k] * (b - a)
        s = np.clip((t - start) / max(b - start, 1e-9), 0.0, 1.0)
        s = s**3 * (10 - 15 * s + 6 * s**2)  # minimum jerk
        inside = (t >= a) & (t <= b) if k < n - 2 else t >= a
        path[inside] = way[k] + s[inside, None] * (way[k + 1] - way[k])
    return path


def _reach_targets(rng: np.random.Generator, T: int, arm: float, side: float) -> np.ndarray:
    """A wrist path [T, 3] from the shoulder: 2-4 targets in front and to the arm's side,
    near and far in turn (40-65 % and 75-93 % of the arm's length), reached one after the
    other by minimum-jerk moves in spherical coordinates, each with a pause at its target
    (`keyframes`)."""
    n = int(rng.integers(2, 5))
    near = rng.random() < 0.5
    rho = np.array(
        [rng.uniform(0.4, 0.65) if (k % 2 == 0) == near else rng.uniform(0.75, 0.93)
         for k in range(n)]
    ) * arm  # fmt: skip
    az = side * rng.uniform(-0.2, 1.3, size=n)
    el = rng.uniform(-0.7, 0.9, size=n)
    way = np.column_stack([rho, az, el])
    path = keyframes(rng, T, way)
    r, azi, ele = path.T
    return np.column_stack([r * np.cos(ele) * np.cos(azi), r * np.cos(ele) * np.sin(azi),
                            r * np.sin(ele)])  # fmt: skip


# --------------------------------------------------------------------------------------------
# the gait


def _phases(plan: BodyPlan, rng: np.random.Generator) -> tuple[dict[tuple[str, str], float], str]:
    """Gait phase (cycles) of every limb, keyed (role, limb), and the gait's name."""
    legs: dict[str, float] = {}
    if plan.family == "quadruped":
        gait = list(QUADRUPED_GAITS)[int(rng.integers(len(QUADRUPED_GAITS)))]
        for limb, p in QUADRUPED_GAITS[gait].items():
            legs[limb] = p + rng.uniform(-0.03, 0.03)
        return {("leg", k): v for k, v in legs.items()}, gait
    limbs = {s.limb for s in plan.segments if s.role == "leg"}
    pairs = sorted({limb[:-1] for limb in limbs})
    wave = rng.uniform(0.15, 0.4)  # a tree's pairs step one after the other
    for j, pair in enumerate(pairs):
        for side, _ in SIDES:
            legs[pair + side] = j * wave + (0.5 if side == "r" else 0.0)
    phases = {("leg", k): v for k, v in legs.items()}
    for side, _ in SIDES:  # arms swing against the leg of their side
        phases[("arm", side)] = legs[pairs[0] + side] + 0.5
    return phases, "walk"


def _wave(rng: np.random.Generator, t: np.ndarray, amp, hz=(0.15, 0.6)) -> np.ndarray:
    """One slow sine: amplitude uniform in `amp`, frequency in `hz`, random phase."""
    return rng.uniform(*amp) * np.sin(2 * np.pi * rng.uniform(*hz) * t + rng.uniform(0, 2 * np.pi))


def draw_motion(
    plan: BodyPlan,
    rng: np.random.Generator,
    T: int,
    fps: float,
    scale: float = 1.0,
    start_yaw: float | None = None,
    reach_probability: float = 0.0,
    still_girdle: float = 0.0,
    big_moves: float = 0.0,
    still_trunk: float = 0.0,
) -> BodyMotion:
    """The joint signals of one episode of `plan`, from `rng`.

    `scale` multiplies every periodic amplitude of the joints and of the root's sway (the same
    draws); the reach (a person's arm, with probability `reach_probability`) is drawn last, so
    the rest of the motion is that of the same seed without it. With probability `still_girdle`
    (drawn after the reach, and not at all when 0) the collar bones keep their first pose for
    the whole episode, as in motion-capture skeletons whose clavicles barely turn: the shoulders
    and the thorax then move as one rigid part, and the neck against it. With probability
    `big_moves` (a person's; drawn after the still girdle, and not at all when 0) the limbs and
    trunk also pass through big poses (`big_poses`). With probability `still_trunk` (a
    person's; drawn last, and not at all when 0) the trunk's balls and the base of the neck keep
    their first pose, as in a walk captured by motion capture, whose spine barely bends: the
    pelvis, the hips, the thorax and the neck then move as one rigid part."""
    t = np.arange(T) / fps
    hz = rng.uniform(*GAIT_SPEED) * math.sqrt(G / plan.leg_length) / (2 * math.pi)
    phase0 = rng.uniform(0, 2 * math.pi)
    phases, gait = _phases(plan, rng)
    main = 2 * math.pi * hz * t + phase0

    def limb_phase(s) -> np.ndarray:
        return main + 2 * math.pi * phases[(s.role, s.limb)]

    def u(lo: float, hi: float) -> float:
        return rng.uniform(lo, hi)

    # root: turns at a varying rate, sways with the gait
    yaw0 = u(-math.pi, math.pi) if start_yaw is None else float(start_yaw)
    rate = u(0.1, 0.35) * (1.0 if rng.random() < 0.5 else -1.0)
    turn_hz, turn_amp, turn_phi = u(0.1, 0.4), u(0.0, 0.3), u(0, 2 * math.pi)
    w_t = 2 * math.pi * turn_hz
    yaw = yaw0 + rate * t + turn_amp / w_t * (math.cos(turn_phi) - np.cos(w_t * t + turn_phi))
    yaw = yaw + scale * u(0.02, 0.08) * np.sin(main + u(-0.5, 0.5))
    pitch = u(-0.05, 0.1) + scale * u(0.01, 0.04) * np.sin(2 * main + u(0, 2 * math.pi))
    roll = scale * u(0.02, 0.05) * np.sin(main + u(-0.5, 0.5))
    root = ball(np.zeros(T), np.zeros(T), yaw)
    root = quat_mul(root, ball(pitch, roll, np.zeros(T)))

    angles: dict[str, np.ndarray] = {}
    stance: dict[str, np.ndarray] = {}
    swing, (flex0, flex_amp) = SWING[plan.family], FLEX[plan.family]
    tail = (u(0.5, 2.0), u(0.15, 0.5), u(0, 2 * math.pi))  # one wag for the whole tail
    for s in plan.segments:
        if s.joint == "free":
            continue
        side = 1.0 if "l" in s.limb else -1.0  # limbs are named l, r, lh, rf, 0l, ...
        if s.role == "trunk":  # bends forward twice a cycle, sideways once, twists against
            bob = u(0.03, 0.08) * np.sin(2 * main + u(0, 2 * math.pi))
            sway = u(0.04, 0.1) * np.sin(main + u(0, 2 * math.pi))
            twist = u(0.06, 0.15) * np.sin(main + math.pi + u(-0.3, 0.3))
            q = ball(
                u(-0.05, 0.15) + scale * (bob + _wave(rng, t, (0.05, 0.12))),
                scale * (sway + _wave(rng, t, (0.02, 0.06))),
                scale * (twist + _wave(rng, t, (0.03, 0.1))),
            )
        elif s.role == "neck":  # looks about, nods with the steps
            amp = scale / (1 + s.level)  # further segments of a long neck turn less
            nod = _wave(rng, t, (0.1, 0.3)) + u(0.02, 0.06) * np.sin(2 * main + u(0, 2 * math.pi))
            q = ball(
                u(-0.2, 0.2) + amp * nod,
                amp * _wave(rng, t, (0.05, 0.15)),
                amp * _wave(rng, t, (0.2, 0.6)),
            )
        elif s.role == "collar":  # the shoulder girdle lifts and comes forward with the arm
            ph = main + 2 * math.pi * phases[("arm", s.limb)]
            q = ball(
                scale * u(0.0, 0.05) * np.sin(ph + u(-0.5, 0.5)),
                side * (u(-0.05, 0.1) + scale * _wave(rng, t, (0.05, 0.12))),
                scale * (u(0.04, 0.1) * np.sin(ph + u(-0.5, 0.5)) + _wave(rng, t, (0.0, 0.05))),
            )
        elif s.role == "tail":
            wag_hz, wag_amp, wag_phi = tail
            lag = s.level * u(0.4, 0.9)
            q = ball(
                scale * _wave(rng, t, (0.1, 0.3)),
                scale * _wave(rng, t, (0.05, 0.1)),
                scale * wag_amp * u(0.7, 1.2) * np.sin(2 * math.pi * wag_hz * t + wag_phi - lag),
            )
        elif s.level == 0:  # hip or shoulder: swings forward and back
            amp = swing if s.role == "leg" else (0.15, 0.45)
            out = u(0.0, 0.08) if s.role == "leg" else u(0.05, 0.2)
            ph = limb_phase(s)
            if s.role == "leg":  # a foot stands while its hip swings back: d/dt sin(ph) < 0
                stance[s.limb] = np.cos(ph) < 0
            q = ball(
                -(u(-0.05, 0.15) + scale * u(*amp) * np.sin(ph)),
                side * (out + scale * u(0.03, 0.08) * np.sin(ph + u(-1, 1))),
                scale * u(0.03, 0.1) * np.sin(ph + u(-1, 1)),
            )
        elif s.role == "leg" and plan.family == "human" and s.level == 2:  # ankle
            q = u(-0.1, 0.1) + scale * u(0.15, 0.3) * np.sin(limb_phase(s) + u(-0.5, 0.5))
        elif s.role == "leg":  # knee-like: flexes while the foot swings forward
            lift = ((1 + np.cos(limb_phase(s) + u(-0.4, 0.4))) / 2) ** 2
            q = u(*flex0) + scale * u(*flex_amp) * lift
        else:  # elbow-like
            q = u(0.15, 0.5) + scale * u(0.2, 0.5) * (0.5 + 0.5 * np.sin(limb_phase(s) + u(-1, 1)))
        if s.joint == "ball" and q.ndim == 1:  # a ball where a hinge would be: bend, and sway
            flex = quat_axis(s.axis, q)
            q = quat_mul(flex, ball(np.zeros(T), scale * _wave(rng, t, (0.05, 0.15)),
                                    scale * _wave(rng, t, (0.05, 0.15))))  # fmt: skip
        angles[s.name] = q

    reach = None
    if plan.reach and rng.random() < reach_probability:
        side_name, side = SIDES[int(rng.integers(2))]
        upper, fore, wrist = plan.reach[side_name]
        l1 = float(np.linalg.norm(plan.segment(fore).pos))
        l2 = float(np.linalg.norm(plan.segment(fore).ends[wrist]))
        targets = _reach_targets(rng, T, l1 + l2, side)
        angles[upper], angles[fore] = reach_ik(targets, l1, l2, side)
        reach = (side_name, targets)
    still: tuple[str, ...] = ()

    def hold(names: list[str]) -> None:  # these segments keep their first pose
        nonlocal still
        for name in names:
            angles[name] = np.repeat(angles[name][:1], T, axis=0)
        still = still + tuple(names)

    collars = [s.name for s in plan.segments if s.role == "collar"]
    if collars and still_girdle > 0 and rng.random() < still_girdle:
        hold(collars)
    big = plan.family == "human" and big_moves > 0 and rng.random() < big_moves
    if big:
        reaching = set(plan.reach[reach[0]][:2]) if reach is not None else set()
        big_poses(plan, rng, T, angles, skip=reaching)
    if plan.family == "human" and still_trunk > 0 and rng.random() < still_trunk:
        trunk = (s for s in plan.segments if s.role == "trunk" and s.joint == "ball")
        neck_base = (s for s in plan.segments if s.role == "neck" and s.level == 0)
        hold([s.name for s in (*trunk, *neck_base)])
    return BodyMotion(angles, root, yaw, stance, hz, gait, reach, still, big)


def big_poses(plan: BodyPlan, rng: np.random.Generator, T: int, angles: dict, skip=()) -> None:
    """Turn `angles` (segment -> hinge angle [T] or ball quaternion [T, 4], as `draw_motion`
    draws them) through big poses beside the gait, in place: each hip and shoulder through 2-5
    poses of flexion and abduction (`BIG_MOVES`, `keyframes`), its knee bending with the hip's
    flexion and its elbow by poses of its own (`BIG_BEND`, at most `MAX_BEND`), each trunk ball
    bowed by poses of `BIG_BOW`. Segments in `skip` (a reaching arm's) keep their angles."""
    for s in plan.segments:
        if s.name in skip or s.joint == "free":
            continue
        if s.role == "trunk" and s.joint == "ball":
            bow = keyframes(rng, T, rng.uniform(*BIG_BOW, size=(int(rng.integers(2, 6)), 1)))
            angles[s.name] = quat_mul(ball(bow[:, 0], np.zeros(T), np.zeros(T)), angles[s.name])
        if s.level != 0 or s.role not in BIG_MOVES or s.joint != "ball":
            continue
        side = 1.0 if "l" in s.limb else -1.0
        (flex_lo, flex_hi), (abd_lo, abd_hi) = BIG_MOVES[s.role]
        n = int(rng.integers(2, 6))
        way = np.column_stack([rng.uniform(flex_lo, flex_hi, n), rng.uniform(abd_lo, abd_hi, n)])
        flex, abduct = keyframes(rng, T, way).T
        angles[s.name] = quat_mul(ball(-flex, side * abduct, np.zeros(T)), angles[s.name])
        child = next(
            (
                c
                for c in plan.segments
                if c.parent == s.name and c.level == 1 and c.name not in skip
            ),
            None,
        )
        if child is None or child.joint != "hinge":
            continue
        lo, hi = BIG_BEND[s.role]
        if s.role == "leg":  # a knee lifted high bends
            bend = rng.uniform(lo, hi) * np.maximum(flex, 0.0)
        else:
            bend = keyframes(rng, T, rng.uniform(lo, hi, size=(int(rng.integers(2, 6)), 1)))[:, 0]
        angles[child.name] = np.minimum(angles[child.name] + bend, MAX_BEND)
