"""Episodes: draw an arm scene and its motion from a seed, track it, check it, permute it.

`generate(tasks, settings)` runs a batch of tasks in lockstep (see `arms.tracking`) and returns
one `Episode` per task, in keypoint order permuted at random. An episode depends only on its
task (families, sub-structures, seed) and the settings, never on the rest of its batch.
"""

from __future__ import annotations

import zlib
from collections import deque
from dataclasses import dataclass

import mujoco
import numpy as np

from arms.build import SceneModel, ScenePool
from arms.camera import CameraView, project, sample_view, scene_frame
from arms.families import Blueprint, blueprint, draw_dimensions, get_family
from arms.motion import (
    ELEVATION_MAX,
    SLIDE_CYCLES,
    base_path,
    joint_sines,
    motion,
    motion_3d,
    slide_schedule,
)
from arms.tracking import TrackingProblem, track

PATH_BAND = (0.25, 0.85)  # end-effector radius, as a fraction of the arm's reach
START_BAND = (0.3, 0.8)
GAP = 0.1  # metres between the workspaces of neighbouring arms
ARRANGEMENTS = {
    "horizontal": (1.0, 0.0),
    "vertical": (0.0, 1.0),
    "diagonal": (np.sqrt(0.5), np.sqrt(0.5)),
}


@dataclass(frozen=True)
class Settings:
    """What an episode needs besides its task; built from the generator config."""

    T: int = 200
    fps: float = 50.0
    dynamic: bool = False
    length_min: float = 0.2
    length_max: float = 0.4
    # None: every episode draws its own sizes (link lengths, brackets, shapes); a seed: every
    # episode of one (family, sub-structure) takes the same sizes, drawn from this seed
    dimensions_seed: int | None = None
    slide_amplitude: tuple[float, float] = (0.13, 0.18)  # of the longest link
    slide_law: str = "sine"  # arms.motion.SLIDE_LAWS: how a sliding link changes its length
    slide_cycles: tuple[float, float] = SLIDE_CYCLES  # law "sine": periods per episode
    drive: str = "track"  # arms.motion.DRIVES: hinges track a tip path, or follow one sine each
    min_joint_range: float = 0.3
    max_joint_range: float | None = None  # rad; every hinge moves at most this (None: no limit)
    motion_scale: float = 1.0  # of the amplitudes of the tip path and posture (arms.motion)
    min_length_change: float = 0.1
    max_ik_error: float = 0.02  # of the reach
    max_loop_residual: float = 1e-9  # metres
    damping: float = 0.03  # lambda, as a fraction of the reach
    nullspace_gain: float = 0.2
    permute: bool = True
    spatial: bool = False  # 3-D arms: targets and keypoints x, y, z
    free_base: bool = False  # bases move in the plane along a path of their own
    base_amplitude: float = 0.3  # free base: largest distance from its start, of the reach
    base_yaw: float = 0.5  # free base: largest turn from its start yaw (rad)
    start_yaw: float | None = None  # every base's yaw at the start (rad); None: uniform per arm
    #: camera ranges (tilt, azimuth, perspective, roll), each (low, high); None: no camera
    camera: tuple[tuple[float, float], ...] | None = None
    max_attempts: int = 30
    pad_dofs: int = 16  # per scene
    pad_free: int = 10  # per arm
    pad_sites: int = 32  # per scene


@dataclass(frozen=True)
class Task:
    """One episode to make: the arms of its scene as (family, sub-structure), and its seed."""

    index: int
    arms: tuple[tuple[str, str], ...]
    seed: int


@dataclass
class Episode:
    """One episode in permuted keypoint order (K keypoints, E links, T frames)."""

    index: int
    seed: int
    keypoints: np.ndarray  # [T, K, 2] float64
    links: np.ndarray  # [E, 2]
    link_type: np.ndarray  # [E] codes into arms.families.LINK_TYPES
    link_length: np.ndarray  # [T, E]
    object_id: np.ndarray  # [K]
    structure: str
    substructure: str
    n_links: int
    ik_error: float  # metres, largest tip tracking error
    loop_residual: float  # metres, largest loop-closure gap
    joint_range_min: float  # radians, smallest range over the hinges
    attempts: int
    # with a camera: `keypoints` are its image coordinates [T, K, 2], these the scene's
    keypoints_world: np.ndarray | None = None  # [T, K, 2 or 3] float64
    camera: CameraView | None = None
    camera_centre: np.ndarray | None = None  # [3], the image origin
    camera_extent: float | None = None  # the scene's size; distance = extent / perspective

    @property
    def adjacency(self) -> np.ndarray:
        k = len(self.object_id)
        a = np.zeros((k, k), dtype=np.uint8)
        a[self.links[:, 0], self.links[:, 1]] = 1
        a[self.links[:, 1], self.links[:, 0]] = 1
        return a


def scene_names(arms: tuple[tuple[str, str], ...]) -> tuple[str, str]:
    """(structure, substructure) strings of a scene: one arm 'fam', 'sub'; several 'fam', 'f/s+f/s'."""
    if len(arms) == 1:
        return arms[0]
    return arms[0][0], "+".join(f"{f}/{s}" for f, s in arms)


def parse_substructure(structure: str, substructure: str) -> tuple[tuple[str, str], ...]:
    if "+" not in substructure and "/" not in substructure:
        return ((structure, substructure),)
    return tuple(tuple(p.split("/", 1)) for p in substructure.split("+"))  # type: ignore[misc]


@dataclass
class _Draw:
    """One attempt of one task: everything drawn, ready to track."""

    task: Task
    rng: np.random.Generator
    attempt: int
    bps: list[Blueprint] | None = None
    poses: np.ndarray | None = None
    scene: SceneModel | None = None
    free_dofs: list[list[int]] | None = None
    S: np.ndarray | None = None
    z0: np.ndarray | None = None
    slides: np.ndarray | None = None
    spine_slides: list[np.ndarray] | None = None
    targets: np.ndarray | None = None
    posture: np.ndarray | None = None


def _placements(
    rng: np.random.Generator, reaches: list[float], yaw0: float | None = None
) -> np.ndarray:
    """Base poses [NO, 3] (x, y, yaw): one arm near the origin; several along a line, apart.
    Each yaw is uniform, or `yaw0` for every arm.

    Any number of arms: neighbours on the line sit reach + reach + GAP apart (the jitter across
    the line only adds to it), so the discs of radius `reaches` about the bases never overlap.
    """
    NO = len(reaches)
    yaw = rng.uniform(-np.pi, np.pi, size=NO) if yaw0 is None else np.full(NO, float(yaw0))
    if NO == 1:
        xy = rng.uniform(-0.2, 0.2, size=(1, 2))
    else:
        name = list(ARRANGEMENTS)[int(rng.integers(len(ARRANGEMENTS)))]
        d = np.array(ARRANGEMENTS[name]) * (1.0 if rng.random() < 0.5 else -1.0)
        c = np.zeros(NO)
        for k in range(1, NO):
            c[k] = c[k - 1] + reaches[k - 1] + reaches[k] + GAP
        c -= 0.5 * (c[0] + c[-1])
        perp = np.array([-d[1], d[0]])
        jitter = rng.uniform(-0.05, 0.05, size=NO)
        xy = c[:, None] * d[None, :] + jitter[:, None] * perp[None, :]
    return np.column_stack([xy, yaw])


def _dimensions_rng(
    st: Settings, family: str, substructure: str, rng: np.random.Generator
) -> np.random.Generator:
    """The generator an arm's sizes come from: the episode's own, or one per sub-structure."""
    if st.dimensions_seed is None:
        return rng
    key = zlib.crc32(f"{family}/{substructure}".encode())
    return np.random.default_rng([st.dimensions_seed, key])


def _draw(dr: _Draw, st: Settings, pool: ScenePool) -> None:
    rng, T = dr.rng, st.T
    fams = [get_family(f) for f, _ in dr.task.arms]
    bps, dims = [], []
    for fam, (_, ee) in zip(fams, dr.task.arms):
        dm = draw_dimensions(
            fam, _dimensions_rng(st, fam.name, ee, rng), st.length_min, st.length_max
        )
        dims.append(dm)
        bps.append(blueprint(fam, ee, dm))
    # a free base carries its workspace up to base_amplitude * reach away: space arms for it
    grow = 1.0 + st.base_amplitude if st.free_base else 1.0
    poses = _placements(rng, [bp.reach * grow for bp in bps], st.start_yaw)
    sm = pool.acquire(bps, poses, st.dynamic, st.free_base)
    m, d = sm.model, sm.data
    NO, NV, NZ = len(bps), st.pad_dofs, st.pad_free
    if m.nv > NV or m.nsite > st.pad_sites or max(len(bp.free_hinges) for bp in bps) > NZ:
        raise ValueError("scene larger than the padding: raise pad_dofs, pad_free or pad_sites")
    S = np.zeros((NO, NZ, NV))
    slides = np.zeros((T, NV))
    spine_slides = []
    for o, bp in enumerate(bps):
        free = bp.free_hinges
        hq = sm.hinge_qpos[o]
        for k, h in enumerate(free):
            S[o, k, hq[h]] = 1.0
        for h, combo in bp.couplings.items():
            for master, coeff in combo.items():
                S[o, free.index(master), hq[h]] = coeff
        if st.dynamic:
            ds = slide_schedule(
                rng, T, dims[o].lengths, st.slide_amplitude, st.slide_law, st.slide_cycles
            )
            spine_slides.append(ds)
            for adr, var in sm.slide_qpos[o]:
                slides[:, adr] = ds[:, bp.slides.index(var)]
    if st.spatial:
        z0 = _start_posture_3d(rng, bps, poses, sm, S, slides[0])
    else:
        z0 = _start_posture(rng, st, bps, dims, spine_slides)
    d.qpos[:] = ((S * z0[..., None]).sum(axis=(0, 1)) + slides[0])[: m.nv]
    mujoco.mj_kinematics(m, d)
    D = 3 if st.spatial else 2
    targets = np.zeros((T, NO, D))
    posture = np.zeros((T, NO, NZ))
    path = motion_3d if st.spatial else motion
    for o, bp in enumerate(bps):
        tip0 = d.site_xpos[sm.tip_sites[o], :D].copy()
        nz = len(bp.free_hinges)
        if st.drive == "joints":  # no tip path: the tip goes where the hinges take it
            targets[:, o] = tip0
            posture[:, o, :nz] = joint_sines(rng, T, z0[o, :nz], st.motion_scale)
        else:
            targets[:, o], posture[:, o, :nz] = path(
                rng, T, poses[o, :2], tip0, bp.reach, PATH_BAND, z0[o, :nz], st.motion_scale
            )
    if st.free_base:  # drawn last, so the arms, paths and postures are those of a fixed base
        for o, bp in enumerate(bps):
            _drive_base(rng, st, sm.base_qpos[o], poses[o], bp.reach, slides, targets[:, o])
    dr.bps, dr.poses, dr.scene, dr.S, dr.z0 = bps, poses, sm, S, z0
    dr.slides, dr.spine_slides, dr.targets, dr.posture = slides, spine_slides, targets, posture


def _start_posture(rng, st: Settings, bps, dims, spine_slides) -> np.ndarray:
    """Free-hinge values [NO, NZ] of a planar start posture with the tip well inside the
    workspace: candidates drawn together, the tip radius of each from the spine alone (plane
    geometry), the first that fits is taken."""
    NO, NZ = len(bps), st.pad_free
    z0 = np.zeros((NO, NZ))
    for o, bp in enumerate(bps):
        free = bp.free_hinges
        n, cand = bp.n_links, 32
        zc = rng.uniform(-0.3, 0.3, size=(cand, len(free)))
        bend = rng.uniform(0.3, 1.3, size=(cand, n)) * np.sign(rng.uniform(-1, 1, size=(cand, n)))
        bend[:, 0] = rng.uniform(-np.pi, np.pi, size=cand)
        spine = [free.index(f"h{k}") for k in range(1, n + 1)]
        zc[:, spine] = bend
        lengths = dims[o].lengths + (spine_slides[o][0] if st.dynamic else 0.0)
        ang = np.cumsum(bend, axis=1)
        r = np.hypot((lengths * np.cos(ang)).sum(axis=1), (lengths * np.sin(ang)).sum(axis=1))
        ok = (r > START_BAND[0] * bp.reach) & (r < START_BAND[1] * bp.reach)
        z0[o, : len(free)] = zc[int(np.argmax(ok))]
    return z0


def _start_posture_3d(rng, bps, poses, sm: SceneModel, S: np.ndarray, q0: np.ndarray):
    """Free-hinge values [NO, NZ] of a spatial start posture: 32 candidates per arm (every
    free hinge uniform in +-0.3 rad, the spine hinges in +-1.5 rad, the base yaw in +-pi), the
    tip distance from the base of each by MuJoCo's forward kinematics; the first within
    START_BAND of the reach and ELEVATION_MAX of the base's plane is taken."""
    m, d = sm.model, sm.data
    NO, NZ = S.shape[0], S.shape[1]
    z0 = np.zeros((NO, NZ))
    for o, bp in enumerate(bps):
        free = bp.free_hinges
        cand = 32
        zc = rng.uniform(-0.3, 0.3, size=(cand, len(free)))
        spine = [i for i, h in enumerate(free) if h[0] == "h" and h[1:].split("_")[0].isdigit()]
        zc[:, spine] = rng.uniform(-1.5, 1.5, size=(cand, len(spine)))
        zc[:, free.index("h1")] = rng.uniform(-np.pi, np.pi, size=cand)
        base = np.r_[poses[o, :2], 0.0]
        pick = 0
        for c in range(cand):
            d.qpos[:] = (S[o, : len(free)] * zc[c][:, None]).sum(axis=0)[: m.nv] + q0[: m.nv]
            mujoco.mj_kinematics(m, d)
            rel = d.site_xpos[sm.tip_sites[o]] - base
            r = float(np.linalg.norm(rel))
            low = abs(rel[2]) < np.sin(0.8 * ELEVATION_MAX) * r
            if START_BAND[0] * bp.reach < r < START_BAND[1] * bp.reach and low:
                pick = c
                break
        z0[o, : len(free)] = zc[pick]
    return z0


def _drive_base(
    rng: np.random.Generator,
    st: Settings,
    qpos: list[int],
    pose: np.ndarray,
    reach: float,
    slides: np.ndarray,
    targets: np.ndarray,
) -> None:
    """Draw the path of a free base into `slides` [T, NV] and carry the tip path with it.

    The base joints are prescribed like slide joints; the end-effector path `targets` [T, 2]
    (drawn about the start pose) moves and turns with the base, in place.
    """
    off = base_path(rng, st.T, reach, st.base_amplitude, st.base_yaw)  # [T, 3] world frame
    c, s = np.cos(pose[2]), np.sin(pose[2])
    ax, ay, ayaw = qpos
    slides[:, ax] = c * off[:, 0] + s * off[:, 1]  # the slides run along the base's own axes
    slides[:, ay] = -s * off[:, 0] + c * off[:, 1]
    slides[:, ayaw] = off[:, 2]
    rel = targets[:, :2] - pose[:2]  # (a spatial target's height turns with it unchanged)
    cos_t, sin_t = np.cos(off[:, 2]), np.sin(off[:, 2])
    targets[:, 0] = pose[0] + off[:, 0] + cos_t * rel[:, 0] - sin_t * rel[:, 1]
    targets[:, 1] = pose[1] + off[:, 1] + sin_t * rel[:, 0] + cos_t * rel[:, 1]


def _norm(v: np.ndarray) -> np.ndarray:
    """Lengths of vectors [..., 2 or 3] (hypot for 2, as planar files always had it)."""
    if v.shape[-1] == 2:
        return np.hypot(v[..., 0], v[..., 1])
    return np.sqrt((v * v).sum(axis=-1))


def _finish(dr: _Draw, rec: np.ndarray, qrec: np.ndarray, st: Settings) -> Episode | None:
    """Check a tracked attempt; the episode in permuted order, or None to try again."""
    sm, bps = dr.scene, dr.bps
    kp, links, obj, spine_cols, types = [], [], [], [], []
    offset = 0
    ik_err, loop_res, jr_min, jr_max = 0.0, 0.0, np.inf, 0.0
    ok = True
    for o, bp in enumerate(bps):
        pos = rec[:, sm.keypoint_sites[o]]  # [T, k, D]
        kp.append(pos)
        links.append(np.asarray(bp.edges) + offset)
        types += bp.edge_types
        obj += [o] * len(bp.keypoints)
        spine_cols.append(sum(len(b.edges) for b in bps[:o]) + np.asarray(bp.spine))
        offset += len(bp.keypoints)
        tip = rec[:, sm.tip_sites[o]]
        # driven hinges follow no tip path: nothing to track, no tracking error
        err = 0.0 if st.drive == "joints" else float(np.max(_norm(tip - dr.targets[:, o])))
        ik_err = max(ik_err, err)
        ok &= err <= st.max_ik_error * bp.reach
        hinges = list(sm.hinge_qpos[o].values())
        rng_ = np.ptp(qrec[:, hinges], axis=0)
        jr_min = min(jr_min, float(rng_.min()))
        jr_max = max(jr_max, float(rng_.max()))
    for a, c in sm.loop_sites:
        loop_res = max(loop_res, float(np.max(_norm(rec[:, a] - rec[:, c]))))
    ok &= jr_min >= st.min_joint_range and loop_res <= st.max_loop_residual
    ok &= st.max_joint_range is None or jr_max <= st.max_joint_range
    keypoints = np.concatenate(kp, axis=1)
    links_a = np.concatenate(links, axis=0)
    length = _norm(keypoints[:, links_a[:, 0]] - keypoints[:, links_a[:, 1]])
    if st.dynamic:
        for cols in spine_cols:
            ll = length[:, cols]
            ok &= bool(np.all(0.5 * np.ptp(ll, axis=0) >= st.min_length_change * ll.mean(axis=0)))
    if not ok:
        return None
    structure, substructure = scene_names(dr.task.arms)
    K = keypoints.shape[1]
    perm = np.random.default_rng([dr.task.seed, 1]).permutation(K) if st.permute else np.arange(K)
    inv = np.argsort(perm)
    new_links = np.sort(inv[links_a], axis=1)
    world = keypoints[:, perm]
    view = centre = extent = None
    observed = world
    if st.camera is not None:  # its own stream: the scene is the one made without a camera
        view = sample_view(np.random.default_rng([dr.task.seed, 2]), *st.camera)
        centre, extent = scene_frame(world)
        observed = project(world, view, centre, extent)
    return Episode(
        index=dr.task.index,
        seed=dr.task.seed,
        keypoints=observed,
        links=new_links,
        link_type=np.asarray(types, dtype=np.int8),
        link_length=length,
        object_id=np.asarray(obj)[perm],
        structure=structure,
        substructure=substructure,
        n_links=max(bp.n_links for bp in bps),
        ik_error=ik_err,
        loop_residual=loop_res,
        joint_range_min=jr_min,
        attempts=dr.attempt + 1,
        keypoints_world=None if view is None else world,
        camera=view,
        camera_centre=centre,
        camera_extent=extent,
    )


_POOL = ScenePool()


def generate(
    tasks: list[Task], st: Settings, pool: ScenePool | None = None, batch: int = 100
) -> list[Episode]:
    """Episodes of `tasks`, in task order; an attempt that fails a check is drawn again.

    Tracking runs in rounds of up to `batch` scenes in lockstep; retries join the next round
    with new tasks, so few rounds run nearly empty.
    """
    pool = pool or _POOL
    queue = deque(_Draw(task=t, rng=np.random.default_rng(t.seed), attempt=0) for t in tasks)
    done: dict[int, Episode] = {}
    while queue:
        pending = [queue.popleft() for _ in range(min(batch, len(queue)))]
        for dr in pending:
            _draw(dr, st, pool)
        B = len(pending)
        NO = len(pending[0].bps)
        lam = np.array([[(st.damping * bp.reach) ** 2 for bp in dr.bps] for dr in pending])
        problem = TrackingProblem(
            scenes=[dr.scene for dr in pending],
            S=np.stack([dr.S for dr in pending]),
            z0=np.stack([dr.z0 for dr in pending]),
            slides=np.stack([dr.slides for dr in pending], axis=1),
            targets=np.stack([dr.targets for dr in pending], axis=1),
            posture=np.stack([dr.posture for dr in pending], axis=1),
            damping=lam.reshape(B, NO),
            gain=st.nullspace_gain,
            n_sites=st.pad_sites,
            joint_drive=st.drive == "joints",
        )
        rec, qrec = track(problem)
        retry = []
        for b, dr in enumerate(pending):
            ep = _finish(dr, rec[:, b], qrec[:, b], st)
            pool.release(dr.scene)
            if ep is not None:
                done[dr.task.index] = ep
            elif dr.attempt + 1 >= st.max_attempts:
                raise RuntimeError(
                    f"episode {dr.task.index} ({scene_names(dr.task.arms)}) failed its checks "
                    f"{st.max_attempts} times; loosen min_joint_range, max_joint_range or "
                    f"max_ik_error"
                )
            else:
                dr.attempt += 1
                retry.append(dr)
        queue.extendleft(reversed(retry))  # first in the next round
    return [done[t.index] for t in tasks]
