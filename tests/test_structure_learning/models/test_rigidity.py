"""The physics baseline: distance rigidity, its fitted threshold, the spanning-tree variant."""

import numpy as np

from structure_learning.data.synthetic import chain_adjacency
from structure_learning.data.synthetic import planar_chain as chain
from structure_learning.models import rigidity


def test_links_are_rigid_and_joints_are_not():
    x = chain(4)
    cv = rigidity.distance_cv(x)
    adj = chain_adjacency(4).astype(bool)
    off = ~np.eye(5, dtype=bool)
    assert cv[adj].max() < 1e-9
    assert cv[off & ~adj].min() > 0.05
    np.testing.assert_allclose(cv, cv.T)
    np.testing.assert_array_equal(rigidity.rigidity_adjacency(x), chain_adjacency(4))


def test_probability_is_one_half_at_the_threshold():
    cv = np.array([[0.0, 0.02, 0.04], [0.02, 0.0, 0.01], [0.04, 0.01, 0.0]])
    p = rigidity.cv_to_probability(cv, threshold=0.02)
    assert p[0, 1] == 0.5
    assert p[1, 2] > 0.5 > p[0, 2]
    assert np.all(np.diag(p) == 0)


def test_batch_matches_single_and_padding_is_ignored():
    a, b = chain(3, seed=1), chain(3, seed=2)
    batch = np.stack([a, b])
    np.testing.assert_allclose(rigidity.distance_cv(batch)[1], rigidity.distance_cv(b))
    padded = np.concatenate([a, np.full((a.shape[0], 2, 2), np.nan)], axis=1)
    cv = rigidity.distance_cv(padded)
    np.testing.assert_allclose(cv[:4, :4], rigidity.distance_cv(a))
    assert np.isinf(cv[0, 4]) and rigidity.rigidity_probs(padded)[0, 4] == 0


def test_fit_threshold_separates_links_from_joints():
    rng = np.random.default_rng(0)
    eps = []
    for s in range(4):
        x = chain(3, seed=s)
        x = x + rng.normal(0, 0.004, x.shape)  # tracking noise: links get cv ~ 0.01
        eps.append((x, chain_adjacency(3)))
    thr = rigidity.fit_threshold(eps)
    cvs = [rigidity.distance_cv(x) for x, _ in eps]
    links = np.concatenate([c[a.astype(bool)] for c, (_, a) in zip(cvs, eps)])
    iu = np.triu_indices(4, 1)
    others = np.concatenate([c[iu][a[iu] == 0] for c, (_, a) in zip(cvs, eps)])
    assert links.max() < thr < others.min()


def test_fit_threshold_reads_schema_arrays():
    x = np.stack([chain(3, seed=0), chain(3, seed=1)])
    x = np.concatenate([x, np.full(x.shape[:2] + (1, 2), np.nan)], axis=2)  # pad K to 5
    adj = np.zeros((2, 5, 5), np.uint8)
    adj[:, :4, :4] = chain_adjacency(3)
    thr = rigidity.fit_threshold({"keypoints": x, "adjacency": adj, "n_keypoints": [4, 4]})
    assert 0 < thr < 0.05


def test_spanning_tree_keeps_one_tree_per_object():
    # a rigid triangle (3 rigid pairs) and, far away, a separate 2-link chain
    t = 100
    ang = np.linspace(0, 3, t)
    rot = np.stack([np.cos(ang), -np.sin(ang), np.sin(ang), np.cos(ang)], -1).reshape(t, 2, 2)
    tri = np.array([[0, 0], [1, 0], [0.3, 0.8]]) @ rot.transpose(0, 2, 1)
    tri = tri + np.stack([ang, np.sin(ang)], -1)[:, None]
    arm = chain(2, t=t, seed=3, base=(5.0, 0.0))
    x = np.concatenate([tri, arm], axis=1)
    plain = rigidity.rigidity_adjacency(x)
    assert plain[:3, :3].sum() == 6  # all three triangle pairs are rigid
    tree = rigidity.spanning_tree_adjacency(rigidity.distance_cv(x))
    assert tree[:3, :3].sum() == 4  # a tree over 3 keypoints: 2 links
    np.testing.assert_array_equal(tree[3:, 3:], chain_adjacency(2))
    assert tree[:3, 3:].sum() == 0
    labels = rigidity.object_labels(rigidity.distance_cv(x))
    assert len(set(labels[:3])) == 1 and len(set(labels[3:])) == 1 and labels[0] != labels[3]
    p = rigidity.rigidity_tree_probs(x)
    np.testing.assert_array_equal((p >= 0.5).astype(np.uint8), tree)


def test_evaluation_command_prints_both_variants(tmp_path, capsys):
    from structure_learning.data.synthetic import write_synthetic_datasets

    paths = write_synthetic_datasets(tmp_path, n_per_family=4, t=40)
    rigidity.main([str(paths["fixed"]), "--split", "seen"])
    out = capsys.readouterr().out.splitlines()
    rows = {line.split()[0]: line.split() for line in out[2:6]}
    assert set(rows) == {"rigidity", "rigidity_tree", "rigidity*", "rigidity_tree*"}
    # the synthetic chains' links are exactly rigid and every joint turns: the fitted
    # threshold finds every link
    assert float(rows["rigidity*"][3]) == 1.0


def test_link_f1_counts_valid_pairs_only():
    cv = np.array([[[0, 0.001, 1], [0.001, 0, 1], [1, 1, 0]]], float)
    adj = np.array([[[0, 1, 1], [1, 0, 0], [1, 0, 0]]])
    assert rigidity.link_f1(cv, adj, [3], 0.01, False) == (1.0, 0.5, 2 / 3)
    assert rigidity.link_f1(cv, adj, [2], 0.01, False) == (1.0, 1.0, 1.0)


# -- noise: each keypoint's own jitter, still keypoints, objects that noise does not break ----


def pendulum(t=200, seed=0, lengths=(0.30, 0.25, 0.20), fps=50.0):
    """A planar 3-link pendulum hanging from a fixed pivot (keypoint 0), in metres: [T, 4, 2],
    linked in index order; each joint swings by a sine of its own."""
    rng = np.random.default_rng(seed)
    time = np.arange(t)[:, None] / fps
    swing = 0.8 * np.sin(2 * np.pi * rng.uniform(0.4, 1.2, 3) * time + rng.uniform(0, 6.3, 3))
    angles = np.cumsum(swing, axis=1) - np.pi / 2
    steps = np.asarray(lengths)[None, :, None] * np.stack([np.cos(angles), np.sin(angles)], -1)
    return np.concatenate([np.zeros((t, 1, 2)), np.cumsum(steps, axis=1)], axis=1)


def test_the_tree_of_a_noisy_pendulum_has_n_minus_1_links():
    # 4 keypoints, 5 mm Gaussian noise: each link's distance jitters by 7 mm, so its cv lies
    # above the default threshold and the graph of cv < 0.02 falls apart
    x = pendulum()
    noisy = x + np.random.default_rng(7).normal(0, 0.005, x.shape)
    cv = rigidity.distance_cv(noisy)
    links = chain_adjacency(3).astype(bool)
    assert (cv[links] > rigidity.DEFAULT_CV_THRESHOLD).all()
    assert rigidity.rigidity_adjacency(noisy).sum() == 0
    # rigid within their noise, though: the links' distance varies as the noise alone makes it
    excess = rigidity.noise_excess(noisy)
    others = ~links & ~np.eye(4, dtype=bool)
    assert (excess[links] < 1.5).all() and (excess[others] > rigidity.NOISE_RIGID).all()
    assert len(set(rigidity.object_labels(cv, excess=excess))) == 1  # one object
    tree = rigidity.spanning_tree_adjacency(cv, excess=excess)
    np.testing.assert_array_equal(tree, chain_adjacency(3))
    p = rigidity.rigidity_tree_probs(noisy)
    np.testing.assert_array_equal((p >= 0.5).astype(np.uint8), chain_adjacency(3))
    # and in millimetres the same
    np.testing.assert_allclose(rigidity.rigidity_tree_probs(1000 * noisy), p, atol=1e-9)


def test_jitter_and_motion_are_measured_in_units_of_the_keypoint_itself():
    rng = np.random.default_rng(0)
    for dim in (2, 3):
        still = rng.uniform(0, 1, (1, 6, dim)) + rng.normal(0, 0.01, (200, 6, dim))
        np.testing.assert_allclose(rigidity.jitter_variance(still), 1e-4, rtol=0.25)
        ratio = rigidity.motion_to_jitter(still)
        assert ((0.7 < ratio) & (ratio < 1.4)).all()
        # any units: the same numbers in millimetres
        np.testing.assert_allclose(rigidity.motion_to_jitter(1000 * still), ratio, rtol=1e-9)
        assert rigidity.still_keypoints(still).all()
    moving = chain(3, t=200) + rng.normal(0, 0.01, (200, 4, 2))
    assert (rigidity.motion_to_jitter(moving) > 100).all()
    assert not rigidity.still_keypoints(moving).any()
    # with no noise at all: a motion is a motion, and a keypoint that never moves stands still
    clean = chain(3, t=200)
    clean[:, 0] = [0.5, 0.5]
    assert rigidity.still_keypoints(clean).tolist() == [True, False, False, False]
    # missing frames are left out of both measures
    gappy = moving.copy()
    gappy[50:70, 1] = np.nan
    assert np.isfinite(rigidity.motion_to_jitter(gappy)).all()


def test_the_still_limit_allows_for_few_frames():
    # a keypoint that stands still under white noise is still at 20 frames as at 2000
    rng = np.random.default_rng(3)
    for t in (20, 2000):
        x = rng.normal(0, 1, (200, t, 5, 2))
        assert rigidity.still_keypoints(x).mean() > 0.99
    assert rigidity.still_limit(40) > rigidity.still_limit(400) > rigidity.STILL_RATIO


def test_two_still_keypoints_show_no_link_even_under_noise():
    rng = np.random.default_rng(1)
    arm = chain(2, t=200, seed=4, base=(3.0, 0.0))
    bases = np.array([[0.0, 0.0], [0.4, 0.1]])[None] + rng.normal(0, 0.002, (200, 2, 2))
    x = np.concatenate([bases, arm], axis=1)
    cv = rigidity.distance_cv(x)
    assert np.isinf(cv[0, 1]) and rigidity.rigidity_probs(x)[0, 1] == 0
    assert np.isfinite(cv[0, 2])  # a still keypoint and a moving one: measured as any pair


def _triangle_probs(p: float = 0.99) -> np.ndarray:
    probs = np.full((3, 3), p)
    np.fill_diagonal(probs, 0.0)
    return probs


def test_a_distance_a_hinge_sets_is_no_link_of_its_own():
    x = chain(2, t=150, seed=3)  # two rigid links; the distance 0-2 swings with the hinge at 1
    out = rigidity.hinge_chords(_triangle_probs(), x)
    assert out[0, 2] == out[2, 0] < 0.02
    assert out[0, 1] == out[1, 2] == 0.99
    noisy = x + np.random.default_rng(0).normal(0, 0.002, x.shape)
    assert rigidity.hinge_chords(_triangle_probs(), noisy)[0, 2] < 0.02
    # a pair below the claim is left alone, and so is a triangle without a claimed side
    low = _triangle_probs()
    low[0, 1] = low[1, 0] = 0.3
    np.testing.assert_array_equal(rigidity.hinge_chords(low, x), low)


def test_rigid_triangles_and_triangles_of_two_changing_sides_keep_their_probabilities():
    rng = np.random.default_rng(1)
    t = np.linspace(0, 1, 150)[:, None]
    c, s = np.cos(3 * np.sin(2 * np.pi * t)), np.sin(3 * np.sin(2 * np.pi * t))  # [T, 1]
    shape = np.array([[0.0, 0.0], [1.0, 0.0], [0.3, 0.8]])  # a rigid triangle that turns
    rigid = np.stack([c * shape[:, 0] - s * shape[:, 1], s * shape[:, 0] + c * shape[:, 1]], -1)
    rigid = rigid + t[..., None] + rng.normal(0, 0.003, rigid.shape)
    np.testing.assert_array_equal(
        rigidity.hinge_chords(_triangle_probs(), rigid), _triangle_probs()
    )
    slide = chain(2, t=150, seed=3)
    slide[:, 2] = slide[:, 1] + (slide[:, 2] - slide[:, 1]) * (1 + 0.3 * np.sin(5 * t))
    np.testing.assert_array_equal(
        rigidity.hinge_chords(_triangle_probs(), slide), _triangle_probs()
    )
