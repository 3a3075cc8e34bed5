"""Bodies (dataset=bodies): people, four-legged animals and random trees that walk."""

from __future__ import annotations

import sys

import mujoco
import networkx as nx
import numpy as np
import pytest
import yaml
from helpers.arms import arms_config, file_hash, make

from arms.bodies import (
    BODY_FAMILIES,
    BODY_LINK_TYPES,
    DEFAULT_SIZES,
    TREE_LEGS,
    TREE_MAX_KEYPOINTS,
    body_spec,
    draw_plan,
)
from arms.body_episodes import BodySettings, accepted_run
from arms.body_motion import ball_range, quat_from_matrix, quat_mul
from arms.camera import CameraView, project
from arms.dataset import groups, merge, regenerate, validate
from arms.graphs import isomorphic
from arms.schema import read_episodes

# 2 s (a body's shortest episode), every sub-structure of the trees: 9 episodes
BODIES = ["dataset=bodies", "T=100", "episodes_per_structure=3"]
SUBS = [(f, s) for f, fam in BODY_FAMILIES.items() for s in fam.substructures]
ST = BodySettings()
#: the bodies whose pelvis-thorax link spans a joint that keeps no keypoint
BENDING_BACKS = {("human", "toes"), ("quadruped", "tailless"), ("quadruped", "tail")}

HUMAN_LINKS = {
    "toes": {("pelvis", "thorax"), ("thorax", "neck"), ("neck", "head")}
    | {(a + s, b + s) for s in ("_l", "_r") for a, b in
       [("hip", "knee"), ("knee", "ankle"), ("ankle", "toe"), ("shoulder", "elbow"),
        ("elbow", "wrist")]}
    | {(p, c + s) for s in ("_l", "_r") for p, c in [("pelvis", "hip"), ("thorax", "shoulder")]},
}  # fmt: skip
HUMAN_LINKS["spine"] = HUMAN_LINKS["toes"] - {
    ("pelvis", "thorax"),
    ("ankle_l", "toe_l"),
    ("ankle_r", "toe_r"),
} | {("pelvis", "spine"), ("spine", "thorax")}


def named_links(plan) -> set[frozenset[str]]:
    return {frozenset((plan.keypoints[i], plan.keypoints[j])) for i, j in plan.edges}


@pytest.mark.parametrize("sub,k", [("spine", 17), ("toes", 18)])
def test_a_person_is_the_tree_of_its_joints(sub, k):
    plan = draw_plan("human", sub, np.random.default_rng(3), DEFAULT_SIZES["human"], 0.1)
    assert len(plan.keypoints) == k and len(plan.edges) == k - 1
    g = nx.Graph([(plan.keypoints[i], plan.keypoints[j]) for i, j in plan.edges])
    assert nx.is_tree(g) and g.number_of_nodes() == k
    assert named_links(plan) == {frozenset(e) for e in HUMAN_LINKS[sub]}
    deg = dict(g.degree)
    assert deg["pelvis"] == 3 and deg["thorax"] == 4  # hips and trunk; neck and shoulders
    leaves = {n for n, d in deg.items() if d == 1}
    ends = "toe" if sub == "toes" else "ankle"
    assert leaves == {"head", "wrist_l", "wrist_r", f"{ends}_l", f"{ends}_r"}
    assert all(d == 2 for n, d in deg.items() if n not in leaves | {"pelvis", "thorax"})
    # sites on one rigid body that are not parent and child are no link
    links = named_links(plan)
    assert frozenset(("hip_l", "hip_r")) not in links
    assert frozenset(("shoulder_l", "shoulder_r")) not in links


def test_a_persons_model_has_a_free_root_balls_and_hinges():
    plan = draw_plan("human", "toes", np.random.default_rng(0), DEFAULT_SIZES["human"], 0.1)
    m = body_spec(plan).compile()
    kinds = [int(t) for t in m.jnt_type]
    assert kinds.count(mujoco.mjtJoint.mjJNT_FREE) == 1 and kinds[0] == mujoco.mjtJoint.mjJNT_FREE
    # hips, lumbar spine, chest, lower neck, neck, collar bones, shoulders
    assert kinds.count(mujoco.mjtJoint.mjJNT_BALL) == 10
    assert kinds.count(mujoco.mjtJoint.mjJNT_HINGE) == 6  # knees, ankles, elbows
    hinge = {
        mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_JOINT, j)
        for j in range(m.njnt)
        if m.jnt_type[j] == mujoco.mjtJoint.mjJNT_HINGE
    }
    assert hinge == {f"{p}_{s}" for p in ("shin", "foot", "fore") for s in "lr"}


def test_animals_and_trees_have_their_own_graphs():
    rng = np.random.default_rng(5)
    named = {
        (f, s): draw_plan(f, s, rng, DEFAULT_SIZES[f], 0.1)
        for f in ("human", "quadruped")
        for s in BODY_FAMILIES[f].substructures
    }
    assert len(named["quadruped", "tailless"].keypoints) == 20
    assert len(named["quadruped", "tail"].keypoints) == 23
    for sub, legs in TREE_LEGS.items():
        for _ in range(150):
            plan = draw_plan("tree", sub, rng, DEFAULT_SIZES["tree"], 0.1)
            k = len(plan.keypoints)
            assert k <= TREE_MAX_KEYPOINTS and len(plan.edges) == k - 1
            assert nx.is_tree(nx.Graph(plan.edges))
            assert sum(name.startswith("foot") for name in plan.keypoints) == legs
            assert not any(isomorphic(plan.adjacency(), p.adjacency()) for p in named.values())


@pytest.mark.parametrize("family,sub", SUBS)
def test_links_are_rigid_and_every_joint_moves(family, sub):
    run, _ = accepted_run(family, sub, 11, ST)
    kp = run.keypoints
    e = np.asarray(run.plan.edges)
    length = np.linalg.norm(kp[:, e[:, 0]] - kp[:, e[:, 1]], axis=-1)
    bends = np.zeros(len(e), bool)
    bends[run.plan.bending_links()] = True
    assert np.ptp(length[:, ~bends], axis=0).max() < 1e-6
    # a link across a joint that keeps no keypoint (a back's ball) bends with it, a little
    change = np.ptp(length[:, bends], axis=0) / length[:, bends].mean(axis=0)
    assert ((change > 1e-3) & (change < 0.2)).all()
    names = [tuple(run.plan.keypoints[i] for i in e[n]) for n in np.nonzero(bends)[0]]
    assert names == ([("pelvis", "thorax")] if (family, sub) in BENDING_BACKS else [])
    # the distance across each joint keypoint (its parent to its children) changes: by at
    # least 0.1 mm (a trunk's joints turn little; most by centimetres)
    g = nx.Graph(run.plan.edges)
    parent = dict(nx.bfs_predecessors(g, 0))  # keypoint 0 is the root's
    index = {name: i for i, name in enumerate(run.plan.keypoints)}
    joints = {index[s.site] for s in run.plan.segments if s.site and s.joint != "free"}
    across = [(parent[j], c) for c, j in parent.items() if j in parent and j in joints]
    assert len(across) >= len(run.plan.keypoints) - 7
    for a, c in across:
        assert np.ptp(np.linalg.norm(kp[:, a] - kp[:, c], axis=-1)) > 1e-4, (a, c)
    # every joint MuJoCo poses turns, read from the qpos it is given
    m, q = run.model, run.qpos
    moved = 0
    for j in range(m.njnt):
        adr = int(m.jnt_qposadr[j])
        if m.jnt_type[j] == mujoco.mjtJoint.mjJNT_BALL:
            assert ball_range(q[:, adr : adr + 4]) >= ST.min_joint_range
            moved += 1
        elif m.jnt_type[j] == mujoco.mjtJoint.mjJNT_HINGE:
            assert np.ptp(q[:, adr]) >= ST.min_joint_range
            moved += 1
    assert moved == len(run.plan.segments) - 1  # every segment but the free root


@pytest.mark.parametrize("sub", ["spine", "toes"])
def test_a_persons_shoulders_and_neck_turn_about_the_thorax(sub):
    run, _ = accepted_run("human", sub, 5, ST)
    kp, index = run.keypoints, {name: i for i, name in enumerate(run.plan.keypoints)}

    def spread(a: str, b: str) -> float:
        d = np.linalg.norm(kp[:, index[a]] - kp[:, index[b]], axis=-1)
        return float(np.ptp(d) / d.mean())

    # the collar bones and the lower neck turn on balls at the thorax: fixed distances from it,
    # while the shoulders move against the neck and against each other
    assert spread("thorax", "shoulder_l") < 1e-6 and spread("thorax", "neck") < 1e-6
    assert spread("neck", "shoulder_l") > 0.01 and spread("shoulder_l", "shoulder_r") > 0.005


def test_skeletons_place_the_pelvis_and_the_shoulders_differently():
    plans = [
        draw_plan("human", "toes", np.random.default_rng(s), (1.7, 1.7), 0.0) for s in range(12)
    ]
    drop = [-p.segment("thigh_l").pos[2] / 1.7 for p in plans]
    rise = [p.segment("upper_l").pos[2] / 1.7 for p in plans]
    assert min(drop) < 0.02 and max(drop) > 0.05  # from between the hips to well above them
    assert min(rise) < 0.0 < max(rise)  # shoulders below the thorax, and above it


@pytest.mark.parametrize("family,sub", [("human", "toes"), ("quadruped", "tail"),
                                        ("tree", "six_legs")])  # fmt: skip
def test_the_root_walks_forward_and_turns(family, sub):
    run, _ = accepted_run(family, sub, 2, ST)
    root = run.qpos[:, :3]
    assert np.linalg.norm(root[-1, :2] - root[0, :2]) >= run.plan.leg_length  # in 4 s
    assert np.ptp(run.motion.yaw) >= 0.2
    # it walks where it faces: most of its path runs along its heading
    step = np.diff(root[:, :2], axis=0)
    yaw = run.motion.yaw[:-1]
    ahead = (step * np.column_stack([np.cos(yaw), np.sin(yaw)])).sum()
    assert ahead > 0.5 * np.linalg.norm(step, axis=1).sum()
    # the root faces its heading: its x axis (R e_x = q e_x q*) points along the yaw
    w = run.qpos[:, 3:7]
    ex = quat_mul(quat_mul(w, np.tile([0.0, 1.0, 0.0, 0.0], (len(w), 1))), w * [1, -1, -1, -1])
    facing = np.arctan2(ex[:, 2], ex[:, 1])
    np.testing.assert_allclose(np.angle(np.exp(1j * (facing - run.motion.yaw))), 0.0, atol=1e-9)
    # the lowest point of the feet is on the ground in every frame, nothing is far below it
    np.testing.assert_allclose(run.contacts[..., 2].min(axis=1), 0.0, atol=1e-12)
    assert run.keypoints[..., 2].min() >= -0.01 * run.plan.leg_length


def test_a_standing_foot_does_not_slide():
    run, _ = accepted_run("human", "toes", 4, ST)
    limbs = [limb for _, limb in run.plan.contacts]
    for limb, stands in run.motion.stance.items():
        cols = [c for c, name in enumerate(limbs) if name == limb]
        foot = run.contacts[:, cols]
        low = np.argmin(foot[:, :, 2], axis=1)
        t = np.flatnonzero(stands[:-1])
        assert len(t) > 50
        moved = foot[t + 1, low[t], :2] - foot[t, low[t], :2]
        assert np.abs(moved).max() < 1e-9


def test_a_reaching_hand_reaches_its_targets():
    on = BodySettings(reach_probability=1.0)
    off = BodySettings(reach_probability=0.0)
    run, attempts = accepted_run("human", "spine", 1, on)
    ref, ref_attempts = accepted_run("human", "spine", 1, off)
    assert attempts == ref_attempts == 1
    assert run.motion.reach is not None and ref.motion.reach is None
    assert run.ik_error < 1e-9
    side, targets = run.motion.reach
    fore = run.plan.segment(f"fore_{side}")
    arm = np.linalg.norm(fore.pos) + np.linalg.norm(fore.ends[f"wrist_{side}"])
    reach = np.linalg.norm(targets, axis=1) / arm
    assert reach.min() <= 0.65 and reach.max() >= 0.75  # near and far
    # the reach is drawn last: everything but the reaching arm moves as without it
    arm = {f"elbow_{side}", f"wrist_{side}"}
    same = [i for i, k in enumerate(run.plan.keypoints) if k not in arm]
    np.testing.assert_array_equal(run.keypoints[:, same], ref.keypoints[:, same])
    assert not np.allclose(run.keypoints, ref.keypoints)


def test_a_still_girdle_keeps_the_shoulders_rigid_on_the_thorax():
    still = BodySettings(still_girdle=1.0, reach_probability=0.0)
    moving = BodySettings(reach_probability=0.0)
    run, attempts = accepted_run("human", "toes", 3, still)
    ref, ref_attempts = accepted_run("human", "toes", 3, moving)
    assert attempts == ref_attempts == 1
    assert run.motion.still == ("collar_l", "collar_r") and ref.motion.still == ()
    # a joint held still by design passes the least-range check; the others still must turn
    assert run.joint_range["collar_l"] == 0.0 and run.least_range() >= still.min_joint_range
    k = {name: i for i, name in enumerate(run.plan.keypoints)}

    def spread(r, a, b):  # coefficient of variation of a pair's 3-D distance
        d = np.linalg.norm(r.keypoints[:, k[a]] - r.keypoints[:, k[b]], axis=-1)
        return d.std() / d.mean()

    assert spread(run, "shoulder_l", "shoulder_r") < 1e-9
    assert spread(ref, "shoulder_l", "shoulder_r") > 1e-3
    assert spread(run, "neck", "shoulder_l") > 1e-3  # the neck still turns against the girdle
    # the draw comes after every other one: the legs move as without it
    legs = [i for name, i in k.items() if name.startswith(("hip", "knee", "ankle", "toe"))]
    np.testing.assert_array_equal(run.keypoints[:, legs], ref.keypoints[:, legs])


def test_a_still_trunk_keeps_pelvis_thorax_and_neck_one_rigid_part():
    stiff = BodySettings(still_trunk=1.0, reach_probability=0.0)
    moving = BodySettings(reach_probability=0.0)
    for sub in ("spine", "toes"):
        run, attempts = accepted_run("human", sub, 4, stiff)
        ref, _ = accepted_run("human", sub, 4, moving)
        held = {"abdomen", "chest", "lower_neck"}
        assert set(run.motion.still) == held and ref.motion.still == ()
        assert run.least_range() >= stiff.min_joint_range
        k = {name: i for i, name in enumerate(run.plan.keypoints)}

        def spread(r, a, b, k=k):  # coefficient of variation of a pair's 3-D distance
            d = np.linalg.norm(r.keypoints[:, k[a]] - r.keypoints[:, k[b]], axis=-1)
            return d.std() / d.mean()

        trunk = ["pelvis", "hip_l", "thorax", "neck"] + (["spine"] if sub == "spine" else [])
        for a in trunk:
            for b in trunk:
                if a < b:
                    assert spread(run, a, b) < 1e-9, (sub, a, b)
        assert spread(ref, "pelvis", "neck") > 1e-3
        assert spread(run, "neck", "shoulder_l") > 1e-3  # the girdle still moves
        assert spread(run, "thorax", "head") > 1e-4  # and the head nods
    # animals keep their backs bending; the draw is the last, so legs move as without it
    animal, _ = accepted_run("quadruped", "tail", 4, stiff)
    animal_ref, _ = accepted_run("quadruped", "tail", 4, moving)
    np.testing.assert_array_equal(animal.keypoints, animal_ref.keypoints)
    legs = [i for name, i in k.items() if name.startswith(("hip", "knee", "ankle", "toe"))]
    np.testing.assert_array_equal(run.keypoints[:, legs], ref.keypoints[:, legs])


def _person_beside(sub, settings, ref_settings):
    """The person of seed 5 drawn with `settings` and with `ref_settings` (the same skeleton,
    which it checks), the keypoint index by name and the distance of two keypoints per frame."""
    run, _ = accepted_run("human", sub, 5, settings)
    ref, _ = accepted_run("human", sub, 5, ref_settings)
    assert run.plan.keypoints == ref.plan.keypoints and run.plan.edges == ref.plan.edges
    k = {name: i for i, name in enumerate(run.plan.keypoints)}

    def dist(r, a, b):
        return np.linalg.norm(r.keypoints[:, k[a]] - r.keypoints[:, k[b]], axis=-1)

    return run, ref, k, dist


def test_a_low_thorax_keeps_the_skeleton_and_moves_the_thorax_down_the_chest():
    low = BodySettings(low_thorax=1.0, reach_probability=0.0)
    high = BodySettings(reach_probability=0.0)
    for sub in ("spine", "toes"):
        run, ref, k, dist = _person_beside(sub, low, high)

        # the thorax lower on the chest: nearer the pelvis, farther from the shoulders
        assert dist(run, "pelvis", "thorax").mean() < 0.9 * dist(ref, "pelvis", "thorax").mean()
        assert dist(run, "thorax", "shoulder_l").mean() > dist(ref, "thorax", "shoulder_l").mean()
        # the girdle and the neck now turn on balls above it: those links bend, the rest not
        bending = {run.plan.keypoints[run.plan.edges[n][1]] for n in run.plan.bending_links()}
        ref_bending = {ref.plan.keypoints[ref.plan.edges[n][1]] for n in ref.plan.bending_links()}
        assert bending - ref_bending == {"neck", "shoulder_l", "shoulder_r"}
        assert dist(run, "thorax", "shoulder_l").std() > 1e-3
        assert dist(ref, "thorax", "shoulder_l").std() < 1e-9
        # drawn last: the legs move as without it
        legs = [i for name, i in k.items() if name.startswith(("hip", "knee", "ankle", "toe"))]
        np.testing.assert_array_equal(run.keypoints[:, legs], ref.keypoints[:, legs])
    animal, _ = accepted_run("quadruped", "tail", 5, low)
    animal_ref, _ = accepted_run("quadruped", "tail", 5, high)
    np.testing.assert_array_equal(animal.keypoints, animal_ref.keypoints)


def test_a_high_pelvis_keeps_the_skeleton_and_raises_the_pelvis_above_the_hips():
    high = BodySettings(high_pelvis=1.0, reach_probability=0.0)
    plain = BodySettings(reach_probability=0.0)
    for sub in ("spine", "toes"):
        run, ref, k, dist = _person_beside(sub, high, plain)
        assert run.plan.bending_links() == ref.plan.bending_links()

        # the pelvis keypoint 30-50 % of the thigh above the hips, still rigid with them
        thigh = dist(run, "hip_l", "knee_l").mean()
        mid = (run.keypoints[:, k["hip_l"]] + run.keypoints[:, k["hip_r"]]) / 2
        above = np.linalg.norm(run.keypoints[:, k["pelvis"]] - mid, axis=-1)
        assert 0.3 * thigh - 1e-9 <= above.min() and above.max() <= 0.5 * thigh * 1.2
        assert dist(run, "pelvis", "hip_l").mean() > dist(ref, "pelvis", "hip_l").mean()
        for a, b in (("pelvis", "hip_l"), ("pelvis", "hip_r"), ("hip_l", "hip_r")):
            assert dist(run, a, b).std() < 1e-9
        # every other link keeps its length
        for i, j in run.plan.edges:
            a, b = run.plan.keypoints[i], run.plan.keypoints[j]
            if "pelvis" not in (a, b):
                np.testing.assert_allclose(dist(run, a, b)[0], dist(ref, a, b)[0], atol=1e-9)
    animal, _ = accepted_run("quadruped", "tail", 5, high)
    animal_ref, _ = accepted_run("quadruped", "tail", 5, plain)
    np.testing.assert_array_equal(animal.keypoints, animal_ref.keypoints)


def test_big_moves_lift_the_knees_and_raise_the_arms():
    big = BodySettings(big_moves=1.0, reach_probability=0.0)
    gait = BodySettings(reach_probability=0.0)

    def largest_angle(r, a, b):  # the most a segment turns from hanging down the trunk (deg)
        k = {name: i for i, name in enumerate(r.plan.keypoints)}
        seg = r.keypoints[:, k[b]] - r.keypoints[:, k[a]]
        down = r.keypoints[:, k["pelvis"]] - r.keypoints[:, k["thorax"]]
        cos = (seg * down).sum(-1) / np.linalg.norm(seg, axis=-1) / np.linalg.norm(down, axis=-1)
        return float(np.degrees(np.arccos(np.clip(cos, -1, 1))).max())

    thighs, arms, ref_thighs, ref_arms = [], [], [], []
    for seed in range(6):
        run, _ = accepted_run("human", "spine", seed, big)
        ref, _ = accepted_run("human", "spine", seed, gait)
        assert run.motion.big and not ref.motion.big
        thighs += [largest_angle(run, f"hip{s}", f"knee{s}") for s in ("_l", "_r")]
        arms += [largest_angle(run, f"shoulder{s}", f"elbow{s}") for s in ("_l", "_r")]
        ref_thighs += [largest_angle(ref, f"hip{s}", f"knee{s}") for s in ("_l", "_r")]
        ref_arms += [largest_angle(ref, f"shoulder{s}", f"elbow{s}") for s in ("_l", "_r")]
        # the links keep their lengths: big poses turn joints, they stretch nothing
        for a, b in run.plan.edges:
            if (a, b) not in {tuple(run.plan.edges[i]) for i in run.plan.bending_links()}:
                d = np.linalg.norm(run.keypoints[:, a] - run.keypoints[:, b], axis=-1)
                assert d.std() < 1e-6 * d.mean()
    # a walk swings the thighs by about 30 degrees; big moves lift knees to the hip's height
    assert max(ref_thighs) < 45 and np.median(thighs) > 60
    assert np.median(arms) > np.median(ref_arms) + 30
    # only people make big moves, and the draw comes last: a dog walks as without it
    dog, _ = accepted_run("quadruped", "tail", 0, big)
    dog_ref, _ = accepted_run("quadruped", "tail", 0, gait)
    assert not dog.motion.big
    np.testing.assert_array_equal(dog.keypoints, dog_ref.keypoints)


def test_quaternions_from_matrices():
    rng = np.random.default_rng(0)
    q = rng.normal(size=(50, 4))
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    R = np.stack([np.zeros(9)] * 50)
    for i in range(50):
        mujoco.mju_quat2Mat(R[i], q[i])
    got = quat_from_matrix(R.reshape(-1, 3, 3))
    np.testing.assert_allclose(np.abs((got * q).sum(axis=1)), 1.0, atol=1e-12)


@pytest.fixture(scope="module")
def bodies_file(tmp_path_factory):
    return make(tmp_path_factory.mktemp("bodies") / "b.h5", *BODIES)


def test_a_bodies_file_reads_back(bodies_file):
    ep = read_episodes(bodies_file)
    N, T, K, D = ep["keypoints"].shape
    assert (N, T, K, D) == (9, 100, TREE_MAX_KEYPOINTS, 3)
    assert ep.attrs["dim"] == 3 and ep.attrs["motion"] == "spatial"
    assert yaml.safe_load(ep.attrs["link_types"]) == list(BODY_LINK_TYPES)
    assert set(ep["structure"]) == set(BODY_FAMILIES)
    assert {(f, s) for f, s in zip(ep["structure"], ep["substructure"])} == set(SUBS)
    n = ep["n_keypoints"].astype(int)
    assert np.array_equal(ep["n_links"], n - 1)
    for i in range(N):
        a = ep["adjacency"][i][: n[i], : n[i]]
        assert np.array_equal(a, a.T) and a.sum() == 2 * (n[i] - 1)
        assert nx.is_tree(nx.from_numpy_array(a))
        links = ep["links"][i][: n[i] - 1]
        assert (links >= 0).all() and (ep["links"][i][n[i] - 1 :] == -1).all()
        rigid = np.ptp(ep["link_length"][i][:, : n[i] - 1], axis=0) < 1e-6
        bending = (ep["structure"][i], ep["substructure"][i]) in BENDING_BACKS
        assert (~rigid).sum() == int(bending)  # only the back's pelvis-thorax link bends
        assert np.isnan(ep["keypoints"][i][:, n[i] :]).all()
        assert np.isfinite(ep["keypoints"][i][:, : n[i]]).all()
        assert (ep["object_id"][i][: n[i]] == 0).all()
        assert set(ep["link_type"][i][: n[i] - 1]) <= set(range(len(BODY_LINK_TYPES)))
    # the keypoint order is shuffled: the first branching keypoint is not always the first
    firsts = {int(np.argmax(ep["adjacency"][i].sum(axis=0) >= 3)) for i in range(N)}
    assert len(firsts) > 1
    # 'unseen' tests on the animals, trains on people and trees
    quad = np.flatnonzero(ep["structure"] == "quadruped")
    np.testing.assert_array_equal(np.sort(ep.split("unseen", "test")), quad)
    train = np.r_[ep.split("unseen", "train"), ep.split("unseen", "val")]
    assert not set(ep["structure"][train]) & {"quadruped"} and len(train) == N - len(quad)
    r = regenerate(bodies_file, 3)
    k = n[3]
    np.testing.assert_array_equal(r.keypoints.astype(np.float32), ep["keypoints"][3][:, :k])
    np.testing.assert_array_equal(r.adjacency, ep["adjacency"][3][:k, :k])


def test_same_seed_same_file_and_shards_merge(bodies_file, tmp_path):
    again = make(tmp_path / "again.h5", *BODIES)
    other = make(tmp_path / "other.h5", *BODIES, "seed=1")
    assert file_hash(again) == file_hash(bodies_file)
    assert file_hash(other) != file_hash(bodies_file)
    shards = [make(tmp_path / f"s{i}.h5", *BODIES, f"shard={i}/2") for i in range(2)]
    merged = merge([str(s) for s in shards], str(tmp_path / "m.h5"))
    assert file_hash(merged) == file_hash(bodies_file)


def test_a_camera_sees_bodies_in_two_dimensions(bodies_file, tmp_path):
    path = make(tmp_path / "cam.h5", *BODIES, "camera=tilted")
    cam, world = read_episodes(path), read_episodes(bodies_file)
    assert cam["keypoints"].shape[-1] == 2 and cam.attrs["dim"] == 2
    np.testing.assert_array_equal(cam["keypoints_world"], world["keypoints"])
    for i in (0, 5):
        k = int(cam["n_keypoints"][i])
        image = project(
            cam["keypoints_world"][i][:, :k].astype(np.float64),
            CameraView.from_array(cam["camera_view"][i]),
            cam["camera_centre"][i],
            cam["camera_extent"][i],
        )
        np.testing.assert_allclose(image, cam["keypoints"][i][:, :k], atol=1e-5)
    assert cam["camera_view"][:, 0].max() > 0  # tilted


def test_a_file_of_some_families_has_the_splits_it_can():
    cfg = arms_config("dataset=bodies", "dataset.families=[human,tree]")
    validate(cfg)  # the animals named to test on are not in this file: nothing tests
    assert groups(cfg) == (["human", "tree"], [])
    cfg = arms_config("dataset=bodies", "dataset.unseen_test_families=[tree]")
    assert groups(cfg) == (["human", "quadruped"], ["tree"])


BAD = [
    (["dataset.families=[human,chain3]"], "mixes bodies"),
    (["dataset.kinematics=dynamic"], "rigid"),
    (["dataset.n_objects=2"], "one body"),
    (["T=60"], "at least 2 s"),
    (["free_base=true"], "free_base"),
    (["dataset.sizes.human=[2.0,1.5]"], "dataset.sizes.human"),
    (["+dataset.sizes.dog=[1,2]"], "dataset.sizes.dog"),
    (["dataset.reach_probability=1.5"], "reach_probability"),
    (["dataset.still_girdle=-0.1"], "still_girdle"),
    (["dataset.big_moves=2"], "big_moves"),
    (["dataset.still_trunk=1.5"], "still_trunk"),
    (["dataset.low_thorax=-1"], "low_thorax"),
    (["dataset.high_pelvis=2"], "high_pelvis"),
    (["dataset.proportions=0.7"], "proportions"),
    (["dataset.unseen_test_families=[dog]"], "unseen_test_families"),
]


@pytest.mark.parametrize("args,needle", BAD)
def test_bad_body_input_exits_2_with_one_line(monkeypatch, capsys, tmp_path, args, needle):
    from arms.__main__ import main

    argv = ["arms", "dataset=bodies", *args, f"paths.data_dir={tmp_path}"]
    monkeypatch.setattr(sys, "argv", argv)
    with pytest.raises(SystemExit) as err:
        main()
    _, stderr = capsys.readouterr()
    assert err.value.code == 2
    assert len(stderr.strip().splitlines()) == 1 and needle in stderr, stderr
