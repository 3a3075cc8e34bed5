"""What the generated episodes promise: rigid links, constant total length, closed loops,
moving joints, a consistent permutation, a complete schema and an honest 'unseen' split."""

from __future__ import annotations

import numpy as np
import pytest

from arms.episodes import Settings, Task, generate
from arms.families import LINK_TYPES, REGISTRY, blueprint, draw_dimensions
from arms.graphs import find_isomorphic_pair, isomorphic
from arms.schema import ARRAYS, SCHEMA_VERSION, read_episodes


def _lengths(ep, i):
    """Per-frame lengths [T, E] of the links of episode i, from the stored float32 keypoints."""
    links = ep["links"][i]
    links = links[links[:, 0] >= 0]
    p = ep["keypoints"][i].astype(np.float64)
    return np.linalg.norm(p[:, links[:, 0]] - p[:, links[:, 1]], axis=-1)


@pytest.mark.parametrize("name", ["fixed", "multi_fixed", "spatial_fixed"])
def test_fixed_links_keep_their_length(datasets, name):
    ep = read_episodes(datasets[name])
    for i in range(len(ep)):
        ll = _lengths(ep, i)
        rel = (ll.max(0) - ll.min(0)) / ll.mean(0)
        assert rel.max() < 1e-5, (i, rel.max())
        np.testing.assert_allclose(ep["link_length"][i][:, : ll.shape[1]], ll, rtol=1e-5)


@pytest.mark.parametrize("name", ["dynamic", "multi_dynamic", "spatial_dynamic"])
def test_dynamic_links_change_but_total_length_is_constant(datasets, name):
    ep = read_episodes(datasets[name])
    arm = LINK_TYPES.index("arm")
    for i in range(len(ep)):
        ll = _lengths(ep, i)
        types = ep["link_type"][i][: ll.shape[1]]
        links = ep["links"][i][: ll.shape[1]]
        obj = ep["object_id"][i]
        for o in np.unique(obj[obj >= 0]):
            spine = (types == arm) & (obj[links[:, 0]] == o)
            assert spine.sum() >= 3
            s = ll[:, spine]
            # every arm link swings by at least +-10 % of its mean length
            assert np.all(0.5 * np.ptp(s, axis=0) >= 0.1 * s.mean(axis=0) - 1e-6)
            total = s.sum(axis=1)
            assert np.ptp(total) / total.mean() < 1e-5, (i, np.ptp(total) / total.mean())
        # side links and end-effector shapes stay rigid in the dynamic setting
        rigid = np.isin(types, [LINK_TYPES.index("branch"), LINK_TYPES.index("end_effector")])
        if rigid.any():
            r = ll[:, rigid]
            assert (np.ptp(r, axis=0) / r.mean(axis=0)).max() < 1e-5


def test_loops_are_closed_and_every_joint_moves(datasets):
    for name, path in datasets.items():
        ep = read_episodes(path)
        assert np.all(ep["loop_residual"] < 1e-9), name
        assert np.all(ep["joint_range_min"] >= 0.3), name
        assert np.all(ep["ik_error"] > 0)
    # families with parallelograms really have a 4-cycle in their graph
    ep = read_episodes(datasets["fixed"])
    for i in np.flatnonzero(np.char.startswith(ep["structure"].astype(str), "parallel")):
        k = ep["n_keypoints"][i]
        a = ep["adjacency"][i][:k, :k].astype(int)
        assert np.trace(np.linalg.matrix_power(a, 4)) > 2 * a.sum()  # closed walks of length 4


def test_joint_motion_is_enforced():
    """A joint-range demand that cannot be met makes the generator give up, loudly."""
    st = Settings(T=30, min_joint_range=50.0, max_attempts=2)
    with pytest.raises(RuntimeError, match="failed its checks"):
        generate([Task(0, (("chain3", "tip"),), 3)], st)


def test_permutation_is_applied_consistently():
    tasks = [Task(i, ((f, "fork"),), 100 + i) for i, f in enumerate(["parallel4", "branch4"])]
    shuffled = generate(tasks, Settings(T=30, permute=True))
    plain = generate(tasks, Settings(T=30, permute=False))
    for s, p in zip(shuffled, plain):
        K = len(p.object_id)
        # recover the permutation from the trajectories alone
        perm = np.array(
            [
                int(np.argmin(np.abs(p.keypoints - s.keypoints[:, j : j + 1]).sum(axis=(0, 2))))
                for j in range(K)
            ]
        )
        assert sorted(perm) == list(range(K)) and not np.array_equal(perm, np.arange(K))
        np.testing.assert_array_equal(s.keypoints, p.keypoints[:, perm])
        np.testing.assert_array_equal(s.adjacency, p.adjacency[np.ix_(perm, perm)])
        np.testing.assert_array_equal(s.object_id, p.object_id[perm])
        np.testing.assert_allclose(s.link_length, p.link_length)
        fam = REGISTRY[p.structure]
        bp = blueprint(fam, "fork", draw_dimensions(fam, np.random.default_rng(0), 0.2, 0.4))
        np.testing.assert_array_equal(p.adjacency, bp.adjacency())


def test_schema_is_complete(datasets):
    for name, path in datasets.items():
        ep = read_episodes(path)
        N, T = ep["keypoints"].shape[:2]
        assert int(ep.attrs["schema_version"]) == SCHEMA_VERSION
        assert {"config", "versions", "families", "link_types"} <= set(ep.attrs)
        for key, (dtype, ndim) in ARRAYS.items():
            a = ep[key]
            assert a.ndim == ndim and len(a) == N, key
            if dtype != "str":
                assert a.dtype == np.dtype(dtype), (key, a.dtype)
        for i in range(N):
            k = int(ep["n_keypoints"][i])
            a = ep["adjacency"][i]
            assert np.array_equal(a, a.T) and not a.diagonal().any()
            assert not a[k:].any() and not a[:, k:].any()
            assert np.isfinite(ep["keypoints"][i][:, :k]).all()
            assert np.isnan(ep["keypoints"][i][:, k:]).all()
            assert (ep["object_id"][i][:k] >= 0).all() and (ep["object_id"][i][k:] == -1).all()
            links = ep["links"][i]
            valid = links[:, 0] >= 0
            rebuilt = np.zeros_like(a)
            rebuilt[links[valid, 0], links[valid, 1]] = 1
            rebuilt[links[valid, 1], links[valid, 0]] = 1
            assert np.array_equal(rebuilt, a) and valid.sum() == a.sum() // 2
            assert np.isnan(ep["link_length"][i][:, ~valid]).all()
            # links join keypoints of the same object only
            obj = ep["object_id"][i]
            assert (obj[links[valid, 0]] == obj[links[valid, 1]]).all()
        n_obj = 2 if name.startswith("multi") else 1
        assert {len(np.unique(o[o >= 0])) for o in ep["object_id"]} == {n_obj}
        for split, parts in ep.splits.items():
            allidx = np.concatenate([parts[p] for p in ("train", "val", "test")])
            assert len(np.unique(allidx)) == len(allidx), split
        assert len(np.concatenate(list(ep.splits["seen"].values()))) == N


def test_unseen_split_has_no_test_graph_isomorphic_to_a_train_graph(datasets):
    for name in ("fixed", "multi_dynamic", "spatial_fixed"):
        ep = read_episodes(datasets[name])
        un = ep.splits["unseen"]
        assert set(ep["n_links"][un["test"]]) == {5}
        assert 5 not in set(ep["n_links"][np.concatenate([un["train"], un["val"]])])
        assert (
            find_isomorphic_pair(ep["adjacency"], ep["n_keypoints"], un["train"], un["test"])
            is None
        )
        # the check can fail: a test graph against itself, and against a relabelled copy
        assert find_isomorphic_pair(ep["adjacency"], ep["n_keypoints"], un["test"], un["test"])
        k = int(ep["n_keypoints"][un["test"][0]])
        g = ep["adjacency"][un["test"][0]][:k, :k]
        p = np.random.default_rng(0).permutation(k)
        assert isomorphic(g, g[np.ix_(p, p)])


def test_all_unseen_structures_are_non_isomorphic_to_training_structures():
    """Over every sub-structure (not just a sample): 5-link graphs vs 3/4-link graphs."""
    nx = pytest.importorskip("networkx")
    rng = np.random.default_rng(0)
    names = ["chain3", "chain4", "parallel3", "parallel4", "branch3", "branch4", "truss4"]
    train = [
        blueprint(REGISTRY[f], e, draw_dimensions(REGISTRY[f], rng, 0.2, 0.4)).adjacency()
        for f in names
        for e in REGISTRY[f].end_effectors
    ]
    fam = REGISTRY["parallel5"]
    test = [
        blueprint(fam, e, draw_dimensions(fam, rng, 0.2, 0.4)).adjacency()
        for e in fam.end_effectors
    ]
    for a in test:
        for b in train:
            assert not isomorphic(a, b)
            assert not nx.is_isomorphic(nx.from_numpy_array(a), nx.from_numpy_array(b))


def test_registry_meets_the_thesis_counts():
    names = [
        "chain3",
        "chain4",
        "parallel3",
        "parallel4",
        "branch3",
        "branch4",
        "truss4",
        "parallel5",
    ]
    fams = [REGISTRY[n] for n in names]
    assert sum(len(f.end_effectors) for f in fams) >= 32
    assert sum(f.n_links in (3, 4) for f in fams) == 7 and any(f.n_links == 5 for f in fams)
    assert all(f"chain{n}" in REGISTRY for n in range(6, 13))
    small = [f.n_keypoints(e) for f in fams if f.n_links < 5 for e in f.end_effectors]
    large = [f.n_keypoints(e) for f in fams if f.n_links == 5 for e in f.end_effectors]
    assert 6 <= np.mean(small) <= 8.5 and 9 <= np.mean(large) <= 11
