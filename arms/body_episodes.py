"""Episodes of bodies: draw a body and its motion from a seed, pose it frame by frame in MuJoCo,
walk it over the ground, check it, permute it (`python -m arms dataset=bodies`).

The joints are set from their signals (`arms.body_motion`) and `mj_kinematics` places the
sites; no dynamics run. The root's path follows from the feet: the lowest ground-contact
point of every frame touches the ground (z = 0) and stays where it is until the next frame, so
a stance foot does not slide and the body walks where its legs carry it, turning as its root
turns. An episode is then permuted and seen through the camera exactly as an arm's
(`arms.episodes`): the same random streams of its seed.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from arms.bodies import (
    DEFAULT_SIZES,
    HIGH_PELVIS,
    LOW_THORAX,
    BodyPlan,
    body_spec,
    draw_plan,
    lower_thorax,
    raise_pelvis,
)
from arms.body_motion import BodyMotion, ball_range, draw_motion
from arms.build import _template
from arms.camera import project, sample_view, scene_frame
from arms.episodes import Episode, Task, scene_names

PREFIX = "o0/"


@dataclass(frozen=True)
class BodySettings:
    """What a body episode needs besides its task; built from the generator config."""

    T: int = 200
    fps: float = 50.0
    #: (family, (low, high)): a person's height, an animal's shoulder height, a tree's leg (m)
    sizes: tuple[tuple[str, tuple[float, float]], ...] = tuple(DEFAULT_SIZES.items())
    proportions: float = 0.1  # every segment length times 1 +- this
    reach_probability: float = 0.5  # a person's hand reaches for targets in this share
    still_girdle: float = 0.0  # a person's collar bones keep still in this share
    big_moves: float = 0.0  # a person's limbs pass through big poses in this share
    still_trunk: float = 0.0  # a person's spine and neck base keep still in this share
    low_thorax: float = 0.0  # a person's thorax keypoint sits lower on the chest in this share
    high_pelvis: float = 0.0  # a person's pelvis keypoint sits higher above the hips in this share
    min_joint_range: float = 0.15  # rad; every ball and hinge turns at least this much
    motion_scale: float = 1.0  # of the joints' periodic amplitudes (arms.body_motion)
    min_speed: float = 0.25  # leg lengths per second: the root's distance from start to end
    min_turn_rate: float = 0.05  # rad per second: the range of the root's heading
    max_sink: float = 0.01  # leg lengths: the deepest a keypoint may go below the ground
    start_yaw: float | None = None  # the heading at the start (rad); None: uniform
    permute: bool = True
    #: camera ranges (tilt, azimuth, perspective, roll), each (low, high); None: no camera
    camera: tuple[tuple[float, float], ...] | None = None
    max_attempts: int = 30

    def size(self, family: str) -> tuple[float, float]:
        return dict(self.sizes)[family]


@dataclass
class BodyRun:
    """One posed body over an episode, in the plan's keypoint order (before permutation)."""

    plan: BodyPlan
    motion: BodyMotion
    model: mujoco.MjModel
    qpos: np.ndarray  # [T, nq]
    keypoints: np.ndarray  # [T, K, 3] world (m)
    contacts: np.ndarray  # [T, C, 3] world (m): the points of the feet (plan.contacts)
    joint_range: dict[str, float]  # joint (segment) -> range over the episode (rad)
    travel: float  # m, from the root's start to its end
    turn: float  # rad, range of the root's heading
    ik_error: float  # m, largest distance of a reaching wrist from its target

    def least_range(self) -> float:
        """The least range of a joint meant to move (those held still by design left out)."""
        return min(r for name, r in self.joint_range.items() if name not in self.motion.still)

    def ok(self, st: BodySettings) -> bool:
        seconds = st.T / st.fps
        leg = self.plan.leg_length
        return (
            self.least_range() >= st.min_joint_range
            and self.travel >= st.min_speed * leg * seconds
            and self.turn >= st.min_turn_rate * seconds
            # nothing sinks into the ground (a tree's long tail or low knee can)
            and float(self.keypoints[..., 2].min()) >= -st.max_sink * leg
        )


def compile_body(plan: BodyPlan) -> mujoco.MjModel:
    """The scene template with the body attached under prefix `o0/`."""
    spec = _template().copy()
    spec.compiler.degree = False
    spec.attach(body_spec(plan), prefix=PREFIX, frame=spec.worldbody.add_frame())
    return spec.compile()


def walk(contacts: np.ndarray, limbs: list[str], stance: dict[str, np.ndarray], start):
    """Root positions [T, 3] from the contact points [T, C, 3] relative to the root, each on
    the leg `limbs[c]`, and whether each leg stands [T] (`stance`).

    Height: the lowest contact point is on the ground (z = 0). Over the ground: the lowest
    point of every standing foot stays put from one frame to the next, so the root moves by the
    opposite of its motion relative to the root (the mean over the standing feet)."""
    T = len(contacts)
    frames = np.arange(T)
    height = -contacts[:, :, 2].min(axis=1)
    step = np.zeros((T - 1, 2))
    weight = np.zeros((T - 1, 1))
    for limb, stands in stance.items():
        cols = [c for c, name in enumerate(limbs) if name == limb]
        foot = contacts[:, cols]
        low = np.argmin(foot[:, :, 2], axis=1)[:-1]  # the same point at t and t + 1
        w = stands[:-1, None].astype(float)
        step += w * (foot[frames[:-1], low, :2] - foot[frames[1:], low, :2])
        weight += w
    step /= np.maximum(weight, 1.0)
    xy = np.asarray(start, dtype=float)[None, :] + np.vstack([np.zeros((1, 2)), np.cumsum(step, 0)])
    return np.column_stack([xy, height])


def simulate(family: str, sub: str, rng: np.random.Generator, st: BodySettings) -> BodyRun:
    """Draw a body and its motion from `rng` and pose it over the episode."""
    plan = draw_plan(family, sub, rng, st.size(family), st.proportions)
    start = rng.uniform(-0.2, 0.2, size=2)
    # the reach, the still girdle, the big moves, then the still trunk are the motion's last
    # draws: a run without them differs in the arms (and with big moves the legs and trunk,
    # with a still trunk the trunk and neck) only
    motion = draw_motion(
        plan,
        rng,
        st.T,
        st.fps,
        st.motion_scale,
        st.start_yaw,
        st.reach_probability,
        st.still_girdle,
        st.big_moves,
        st.still_trunk,
    )
    # last of all, the thorax's place on the chest, then the pelvis keypoint's height above
    # the hips: the rest of the run is the seed's own
    if family == "human" and st.low_thorax > 0 and rng.random() < st.low_thorax:
        plan = lower_thorax(plan, rng.uniform(*LOW_THORAX))
    if family == "human" and st.high_pelvis > 0 and rng.random() < st.high_pelvis:
        plan = raise_pelvis(plan, rng.uniform(*HIGH_PELVIS))
    m = compile_body(plan)
    d = mujoco.MjData(m)
    qpos = np.tile(m.qpos0, (st.T, 1))
    root_adr = 0
    for s in plan.segments:
        adr = int(m.jnt_qposadr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, PREFIX + s.name)])
        if s.joint == "free":
            root_adr = adr
            qpos[:, adr + 3 : adr + 7] = motion.root_quat
            qpos[:, adr : adr + 3] = 0.0  # posed about the origin first; placed by `walk`
        elif s.joint == "ball":
            qpos[:, adr : adr + 4] = motion.angles[s.name]
        else:
            qpos[:, adr] = motion.angles[s.name]

    def sid(name: str) -> int:
        return mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, PREFIX + name)

    kp_ids = np.array([sid(k) for k in plan.keypoints], dtype=np.intp)
    contact_ids = np.array([sid(c) for c, _ in plan.contacts], dtype=np.intp)
    carrier = None
    if motion.reach is not None:  # the body carrying the reaching arm: its frame per frame
        upper = plan.reach[motion.reach[0]][0]
        carrier = mujoco.mj_name2id(
            m, mujoco.mjtObj.mjOBJ_BODY, PREFIX + str(plan.segment(upper).parent)
        )
        cpos, cmat = np.empty((st.T, 3)), np.empty((st.T, 3, 3))
    X = np.empty((st.T, m.nsite, 3))
    for t in range(st.T):
        d.qpos[:] = qpos[t]
        mujoco.mj_kinematics(m, d)
        X[t] = d.site_xpos
        if carrier is not None:
            cpos[t] = d.xpos[carrier]
            cmat[t] = d.xmat[carrier].reshape(3, 3)
    root = walk(X[:, contact_ids], [limb for _, limb in plan.contacts], motion.stance, start)
    qpos[:, root_adr : root_adr + 3] = root
    keypoints = X[:, kp_ids] + root[:, None, :]
    contacts = X[:, contact_ids] + root[:, None, :]
    ik_error = 0.0
    if carrier is not None:
        side, targets = motion.reach
        upper, _, wrist = plan.reach[side]
        goal = cpos + root + np.einsum("tij,tj->ti", cmat, np.asarray(plan.segment(upper).pos)
                                       + targets)  # fmt: skip
        ik_error = float(np.linalg.norm(keypoints[:, plan.keypoints.index(wrist)] - goal,
                                        axis=1).max())  # fmt: skip
    ranges = {
        name: ball_range(q) if q.ndim == 2 else float(np.ptp(q))
        for name, q in motion.angles.items()
    }
    return BodyRun(
        plan=plan,
        motion=motion,
        model=m,
        qpos=qpos,
        keypoints=keypoints,
        contacts=contacts,
        joint_range=ranges,
        travel=float(np.linalg.norm(root[-1, :2] - root[0, :2])),
        turn=float(np.ptp(motion.yaw)),
        ik_error=ik_error,
    )


def _episode(task: Task, run: BodyRun, st: BodySettings, attempts: int) -> Episode:
    """The episode of a run in permuted keypoint order, seen by the camera if there is one."""
    plan = run.plan
    K = len(plan.keypoints)
    links = np.asarray(plan.edges, dtype=np.intp)
    length = np.linalg.norm(run.keypoints[:, links[:, 0]] - run.keypoints[:, links[:, 1]], axis=-1)
    perm = np.random.default_rng([task.seed, 1]).permutation(K) if st.permute else np.arange(K)
    inv = np.argsort(perm)
    world = run.keypoints[:, perm]
    view = centre = extent = None
    observed = world
    if st.camera is not None:  # its own stream: the scene is the one made without a camera
        view = sample_view(np.random.default_rng([task.seed, 2]), *st.camera)
        centre, extent = scene_frame(world)
        observed = project(world, view, centre, extent)
    structure, substructure = scene_names(task.arms)
    return Episode(
        index=task.index,
        seed=task.seed,
        keypoints=observed,
        links=np.sort(inv[links], axis=1),
        link_type=np.asarray(plan.edge_types, dtype=np.int8),
        link_length=length,
        object_id=np.zeros(K, dtype=np.int64),
        structure=structure,
        substructure=substructure,
        n_links=len(plan.edges),
        ik_error=run.ik_error,
        loop_residual=0.0,
        joint_range_min=run.least_range(),
        attempts=attempts,
        keypoints_world=None if view is None else world,
        camera=view,
        camera_centre=centre,
        camera_extent=extent,
    )


def accepted_run(family: str, sub: str, seed: int, st: BodySettings) -> tuple[BodyRun, int]:
    """The first run drawn from `seed` that passes its checks, and the attempts it took."""
    rng = np.random.default_rng(seed)
    for attempt in range(st.max_attempts):
        run = simulate(family, sub, rng, st)
        if run.ok(st):
            return run, attempt + 1
    raise RuntimeError(
        f"a {family}/{sub} body (seed {seed}) failed its checks {st.max_attempts} times; "
        "lower min_joint_range"
    )


def make_episode(task: Task, st: BodySettings) -> Episode:
    """The episode of `task`; an attempt that fails a check is drawn again from its stream."""
    if len(task.arms) != 1:
        raise ValueError("a body episode holds one body")
    run, attempts = accepted_run(*task.arms[0], task.seed, st)
    return _episode(task, run, st, attempts)


def generate(tasks: list[Task], st: BodySettings) -> list[Episode]:
    """Episodes of `tasks`, in task order (posed one at a time: no tracking to batch)."""
    return [make_episode(t, st) for t in tasks]
