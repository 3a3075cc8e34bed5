"""Blueprints to MuJoCo: one MjSpec per arm, arms attached with prefixes into the scene template.

Compiling costs about a millisecond, more than tracking a whole episode, so a compiled scene is
kept per topology (the family and sub-structure of every arm, and the setting) and reused:
an episode writes its own link lengths and base poses into the model's position arrays
(`set_geometry`), which is all that forward kinematics and Jacobians read.
"""

from __future__ import annotations

import copy
import dataclasses
import math
from dataclasses import dataclass, field
from functools import lru_cache

import mujoco
import numpy as np

from arms import shared_dir
from arms.families import Blueprint

TEMPLATE = shared_dir("mjcf_templates") / "scene.xml"
LINK_RADIUS = 0.012
#: the joints of a free base, in qpos order: (type, axis in the base's frame at yaw 0)
BASE_JOINTS = {
    "base_x": (mujoco.mjtJoint.mjJNT_SLIDE, [1.0, 0.0, 0.0]),
    "base_y": (mujoco.mjtJoint.mjJNT_SLIDE, [0.0, 1.0, 0.0]),
    "base_yaw": (mujoco.mjtJoint.mjJNT_HINGE, [0.0, 0.0, 1.0]),
}


@lru_cache(maxsize=1)
def _template() -> mujoco.MjSpec:
    return mujoco.MjSpec.from_file(str(TEMPLATE))


def _quat_z(angle: float) -> list[float]:
    return [math.cos(angle / 2), 0.0, 0.0, math.sin(angle / 2)]


def _capsule(a, b) -> tuple[list[float], list[float], list[float]]:
    """pos, quat, size of a capsule from a to b in the x-y plane (its axis is the local z)."""
    dx, dy = b[0] - a[0], b[1] - a[1]
    half = 0.5 * math.hypot(dx, dy)
    # rotate z onto the segment direction: 90 deg about the axis perpendicular to both
    yaw = math.atan2(dy, dx)
    cy, sy = math.cos(yaw / 2), math.sin(yaw / 2)
    c45 = math.sqrt(0.5)
    quat = [cy * c45, -sy * c45, c45 * cy, sy * c45]  # yaw about z, then 90 deg about y
    return [0.5 * (a[0] + b[0]), 0.5 * (a[1] + b[1]), 0.0], quat, [LINK_RADIUS, max(half, 1e-4), 0]


def arm_spec(bp: Blueprint, dynamic: bool, free_base: bool = False) -> mujoco.MjSpec:
    """The MjSpec of one arm; dynamic arms carry a slide joint on every node body.

    A free base carries the planar joints `BASE_JOINTS` (slides along its own x and y, then a
    hinge about z at its origin), which the episode drives along a path of its own.
    """
    spec = mujoco.MjSpec()
    spec.compiler.degree = False
    bodies: dict[str, mujoco.MjsBody] = {}
    for b in bp.bodies:
        parent = spec.worldbody if b.parent is None else bodies[b.parent]
        body = parent.add_body(name=b.name, pos=[b.pos[0], b.pos[1], 0.0], quat=_quat_z(b.angle))
        bodies[b.name] = body
        if b.parent is None and free_base:
            for name, (kind, axis) in BASE_JOINTS.items():
                body.add_joint(name=name, type=kind, axis=axis)
        if b.slide and dynamic:
            body.add_joint(
                name=f"{b.name}_{b.slide}", type=mujoco.mjtJoint.mjJNT_SLIDE, axis=[1, 0, 0]
            )
        for name, axis in b.hinges:  # about z in planar arms; a ball is three in one point
            body.add_joint(name=name, type=mujoco.mjtJoint.mjJNT_HINGE, axis=list(axis))
        # inertia is given, not taken from geoms: a length change then needs no recompile
        body.explicitinertial = True
        body.mass = 0.05
        body.inertia = [1e-4, 1e-4, 1e-4]
        for k, (a, c) in enumerate(b.segments, start=1):
            pos, quat, size = _capsule(a, c)
            body.add_geom(
                name=f"{b.name}_g{k}",
                type=mujoco.mjtGeom.mjGEOM_CAPSULE,
                pos=pos,
                quat=quat,
                size=size,
                contype=0,
                conaffinity=0,
            )
        for name, p in b.sites.items():
            body.add_site(name=name, pos=[p[0], p[1], 0.0])
    for a, c in bp.loops:
        spec.add_equality(
            type=mujoco.mjtEq.mjEQ_CONNECT, objtype=mujoco.mjtObj.mjOBJ_SITE, name1=a, name2=c
        )
    return spec


def scene_spec(
    bps: list[Blueprint], poses: np.ndarray, dynamic: bool, free_base: bool = False
) -> mujoco.MjSpec:
    """The scene template with every arm attached under prefix `o<i>/` at pose (x, y, yaw)."""
    spec = _template().copy()  # a copy costs far less than parsing the file again
    spec.compiler.degree = False
    for o, bp in enumerate(bps):
        x, y, yaw = (float(v) for v in poses[o])
        frame = spec.worldbody.add_frame(pos=[x, y, 0.0], quat=_quat_z(yaw))
        arm = _cached_arm_spec(bp, dynamic, free_base).copy()
        spec.attach(arm, prefix=f"o{o}/", frame=frame)
    return spec


_ARM_SPECS: dict[tuple, mujoco.MjSpec] = {}


def _cached_arm_spec(bp: Blueprint, dynamic: bool, free_base: bool) -> mujoco.MjSpec:
    """The MjSpec of the first arm seen of this topology: `set_geometry` writes the sizes."""
    key = (bp.family, bp.substructure, dynamic, free_base)
    if key not in _ARM_SPECS:
        _ARM_SPECS[key] = arm_spec(bp, dynamic, free_base)
    return _ARM_SPECS[key]


@dataclass
class SceneModel:
    """A compiled scene and the ids the tracker needs, per object."""

    model: mujoco.MjModel
    data: mujoco.MjData
    n_objects: int
    keypoint_sites: list[np.ndarray]  # per object: site ids in blueprint keypoint order
    tip_sites: list[int]
    loop_sites: list[tuple[int, int]]
    hinge_qpos: list[dict[str, int]]  # per object: hinge name -> qpos address (= dof address)
    slide_qpos: list[list[tuple[int, str]]]  # per object: (qpos address, slide variable)
    base_qpos: list[list[int]] = field(default_factory=list)  # per object: x, y, yaw; [] if fixed
    body_ids: list[dict[str, int]] = field(default_factory=list)
    site_ids: list[dict[str, int]] = field(default_factory=list)
    geom_ids: list[dict[str, int]] = field(default_factory=list)
    geometry_ids: tuple | None = None  # filled by set_geometry, shared by copies


def compile_scene(
    bps: list[Blueprint], poses: np.ndarray, dynamic: bool, free_base: bool = False
) -> SceneModel:
    spec = scene_spec(bps, poses, dynamic, free_base)
    sm = _index(spec.compile(), bps, dynamic, free_base)
    set_geometry(sm, bps, poses)  # the spec may be a cached one of other sizes
    return sm


def _index(
    model: mujoco.MjModel, bps: list[Blueprint], dynamic: bool, free_base: bool
) -> SceneModel:
    def sid(name):
        return mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, name)

    def jqpos(name):
        j = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, name)
        if j < 0:
            raise KeyError(name)
        return int(model.jnt_qposadr[j])

    kp_sites, tips, loops, hinges, slides, base = [], [], [], [], [], []
    bodies, sites, geoms = [], [], []
    for o, bp in enumerate(bps):
        p = f"o{o}/"
        kp_sites.append(np.array([sid(p + k) for k in bp.keypoints], dtype=np.intp))
        tips.append(sid(p + bp.tip))
        loops += [(sid(p + a), sid(p + c)) for a, c in bp.loops]
        hinges.append({h: jqpos(p + h) for h in bp.hinges})
        slides.append(
            [(jqpos(f"{p}{b.name}_{b.slide}"), b.slide) for b in bp.bodies if b.slide and dynamic]
        )
        base.append([jqpos(p + name) for name in BASE_JOINTS] if free_base else [])
        bodies.append(
            {
                b.name: mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, p + b.name)
                for b in bp.bodies
            }
        )
        sites.append({s: sid(p + s) for b in bp.bodies for s in b.sites})
        geoms.append(
            {
                f"{b.name}_g{k}": mujoco.mj_name2id(
                    model, mujoco.mjtObj.mjOBJ_GEOM, f"{p}{b.name}_g{k}"
                )
                for b in bp.bodies
                for k in range(1, len(b.segments) + 1)
            }
        )
    assert model.nq == model.nv, "only hinge and slide joints are expected"
    return SceneModel(
        model=model,
        data=mujoco.MjData(model),
        n_objects=len(bps),
        keypoint_sites=kp_sites,
        tip_sites=tips,
        loop_sites=loops,
        hinge_qpos=hinges,
        slide_qpos=slides,
        base_qpos=base,
        body_ids=bodies,
        site_ids=sites,
        geom_ids=geoms,
    )


def _capsules(a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """`_capsule` for many segments at once: a, b [n, 2] -> pos [n, 3], quat [n, 4], size [n, 3]."""
    d = b - a
    yaw = np.arctan2(d[:, 1], d[:, 0])
    cy, sy = np.cos(yaw / 2), np.sin(yaw / 2)
    c45 = np.sqrt(0.5)
    n = len(a)
    pos = np.zeros((n, 3))
    pos[:, :2] = 0.5 * (a + b)
    quat = np.stack([cy * c45, -sy * c45, c45 * cy, sy * c45], axis=1)
    size = np.zeros((n, 3))
    size[:, 0] = LINK_RADIUS
    size[:, 1] = np.maximum(0.5 * np.hypot(d[:, 0], d[:, 1]), 1e-4)
    return pos, quat, size


def _geometry_ids(sm: SceneModel, bps: list[Blueprint]) -> tuple[list[int], list[int], list[int]]:
    """Body, site and geom ids in blueprint order (the same for every scene of a topology)."""
    bid, sid, gid = [], [], []
    for o, bp in enumerate(bps):
        for b in bp.bodies:
            bid.append(sm.body_ids[o][b.name])
            sid += [sm.site_ids[o][name] for name in b.sites]
            gid += [sm.geom_ids[o][f"{b.name}_g{k}"] for k in range(1, len(b.segments) + 1)]
    return bid, sid, gid


def set_geometry(sm: SceneModel, bps: list[Blueprint], poses: np.ndarray) -> None:
    """Write the sizes of `bps` and the base poses into a compiled scene of the same topology."""
    m = sm.model
    if sm.geometry_ids is None:
        sm.geometry_ids = _geometry_ids(sm, bps)
    bid, sid, gid = sm.geometry_ids
    bodies = [b for bp in bps for b in bp.bodies]
    bpos = np.array([b.pos for b in bodies], dtype=float)
    bang = np.array([b.angle for b in bodies], dtype=float)
    roots = [i for i, b in enumerate(bodies) if b.parent is None]
    bpos[roots] = poses[:, :2]
    bang[roots] = poses[:, 2]
    half = 0.5 * bang
    m.body_pos[bid, :2] = bpos
    m.body_quat[bid] = np.stack([np.cos(half), 0 * half, 0 * half, np.sin(half)], axis=1)
    m.site_pos[sid, :2] = [p for b in bodies for p in b.sites.values()]
    if gid:
        seg = np.array([s for b in bodies for s in b.segments], dtype=float)  # [n, 2, 2]
        pos, quat, size = _capsules(seg[:, 0], seg[:, 1])
        m.geom_pos[gid] = pos
        m.geom_quat[gid] = quat
        m.geom_size[gid] = size


class ScenePool:
    """Compiled scenes by topology, handed out and returned so a batch gets distinct copies.

    The first scene of a topology is compiled from its MjSpec; more of the same are copies of
    that model (much cheaper than compiling), each with its own MjData.
    """

    def __init__(self, max_topologies: int = 512) -> None:
        self._free: dict[tuple, list[SceneModel]] = {}
        self._proto: dict[tuple, SceneModel] = {}
        self._max = max_topologies

    def acquire(
        self, bps: list[Blueprint], poses: np.ndarray, dynamic: bool, free_base: bool = False
    ) -> SceneModel:
        key = (tuple((bp.family, bp.substructure) for bp in bps), dynamic, free_base)
        free = self._free.setdefault(key, [])
        if free:
            sm = free.pop()
            set_geometry(sm, bps, poses)
        elif key in self._proto:
            proto = self._proto[key]
            model = copy.copy(proto.model)
            sm = dataclasses.replace(proto, model=model, data=mujoco.MjData(model))
            set_geometry(sm, bps, poses)
        else:
            sm = compile_scene(bps, poses, dynamic, free_base)  # (writes sizes the same way)
            if len(self._proto) >= self._max:  # multi-arm topologies rarely repeat
                old = next(iter(self._proto))
                self._proto.pop(old)
                self._free.pop(old, None)
            self._proto[key] = sm
        sm.key = key  # type: ignore[attr-defined]
        return sm

    def release(self, sm: SceneModel) -> None:
        key = sm.key  # type: ignore[attr-defined]
        if key in self._proto:
            self._free.setdefault(key, []).append(sm)
