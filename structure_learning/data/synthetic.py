"""Small synthetic datasets in the schema of `arms.schema`, for tests and benchmarks.

Planar serial chains moved by numpy forward kinematics (no MuJoCo): joint angles are sums of
random sinusoids, link lengths fixed or (dynamic) oscillating. `dim=3` gives spatial chains:
every link also gets an elevation out of the x-y plane (sums of sinusoids too), keypoints
[T, K, 3] (attrs dim 3). Families `chain3`, `chain4`,
`chain5` by number of links; the `fork` variant adds a rigid two-keypoint end effector.
Splits: `seen` (every family in train, val and test), `unseen` (train and val on 3- and
4-link chains, test on 5-link chains) and `tiny` (train = val = test, for overfitting).
"""

from __future__ import annotations

import numpy as np

from arms.schema import Episodes

FAMILIES = (3, 4, 5)


def _arm(rng: np.random.Generator, n_links: int, fork: bool, t: int, dynamic: bool, dim: int = 2):
    """One arm: keypoints [T, k, dim] and links [(a, b)] in construction order, lengths [T, e]."""
    time = np.arange(t) / t
    base = rng.uniform(-1, 1, size=2)
    lengths = rng.uniform(0.2, 0.5, size=n_links)
    if dynamic:  # each link breathes around its length; the total stays about the same
        phase = rng.uniform(0, 2 * np.pi)
        wave = 0.2 * np.sin(2 * np.pi * rng.integers(1, 4) * time[:, None] + phase)
        sign = np.where(np.arange(n_links) % 2 == 0, 1.0, -1.0)
        seg = lengths[None, :] * (1 + sign[None, :] * wave)
    else:
        seg = np.broadcast_to(lengths, (t, n_links))
    freqs = rng.integers(1, 5, size=n_links)
    amps = rng.uniform(0.3, 1.2, size=n_links)
    phases = rng.uniform(0, 2 * np.pi, size=n_links)
    rel = amps * np.sin(2 * np.pi * freqs * time[:, None] + phases) + rng.uniform(-1, 1, n_links)
    angles = np.cumsum(rel, axis=1)  # [T, n_links], absolute link angles
    steps = seg[..., None] * np.stack([np.cos(angles), np.sin(angles)], -1)  # [T, n, 2]
    if dim == 3:  # links leave the plane: an elevation per link, drawn after the planar draws
        lift = rng.uniform(0.2, 0.8, n_links) * np.sin(
            2 * np.pi * rng.integers(1, 4, n_links) * time[:, None] + rng.uniform(0, 6.3, n_links)
        )
        steps = np.concatenate(
            [steps * np.cos(lift)[..., None], seg[..., None] * np.sin(lift)[..., None]], -1
        )
        base = np.append(base, 0.0)
    joints = base + np.concatenate([np.zeros((t, 1, dim)), np.cumsum(steps, axis=1)], axis=1)
    links = [(a, a + 1) for a in range(n_links)]
    lens = [seg[:, a] for a in range(n_links)]
    kp = [joints]
    if fork:  # two finger keypoints rigidly attached to the last joint
        tip = joints[:, -1]
        for side in (-1.0, 1.0):
            off = angles[:, -1] + side * 0.6
            finger = tip + 0.1 * np.stack([np.cos(off), np.sin(off)] + [0 * off] * (dim - 2), -1)
            kp.append(finger[:, None])
            links.append((n_links, n_links + len(kp) - 1))
            lens.append(np.full(t, 0.1))
    return np.concatenate(kp, axis=1), links, np.stack(lens, 1)


def _padded_arrays(n: int, t: int, k_max: int, e_max: int, dim: int):
    """Empty episode arrays in the schema's padding (NaN positions, -1 indices): keypoints,
    adjacency, object_id, links, link_length, n_keypoints."""
    return (
        np.full((n, t, k_max, dim), np.nan, np.float32),
        np.zeros((n, k_max, k_max), np.uint8),
        np.full((n, k_max), -1, np.int16),
        np.full((n, e_max, 2), -1, np.int16),
        np.full((n, t, e_max), np.nan, np.float32),
        np.zeros(n, np.int16),
    )


def synthetic_episodes(
    n_per_family: int = 8,
    t: int = 50,
    seed: int = 0,
    dynamic: bool = False,
    n_objects: int = 1,
    forks: bool = True,
    dim: int = 2,
) -> Episodes:
    """`n_per_family` episodes of each family (x 2 variants, or only plain chains without
    `forks`), `n_objects` arms per episode, keypoints of `dim` (2 or 3) coordinates."""
    rng = np.random.default_rng(seed)
    variants = (False, True) if forks else (False,)
    specs = [(n, fork) for n in FAMILIES for fork in variants for _ in range(n_per_family)]
    arms_per_ep = []
    for n_links, fork in specs:
        arms_per_ep.append([_arm(rng, n_links, fork, t, dynamic, dim) for _ in range(n_objects)])
    k_max = max(sum(a[0].shape[1] for a in arms) for arms in arms_per_ep)
    e_max = max(sum(len(a[1]) for a in arms) for arms in arms_per_ep)
    n = len(specs)
    keypoints, adjacency, object_id, links, link_length, n_keypoints = _padded_arrays(
        n, t, k_max, e_max, dim
    )
    for e, arms in enumerate(arms_per_ep):
        kp, ln, ll, oid, off = [], [], [], [], 0
        for o, (akp, alinks, alens) in enumerate(arms):
            shift = np.array([3.0 * o, 0.0, 0.0][:dim])  # objects side by side
            kp.append(akp + shift)
            ln += [(a + off, b + off) for a, b in alinks]
            ll.append(alens)
            oid += [o] * akp.shape[1]
            off += akp.shape[1]
        k = off
        perm = rng.permutation(k)  # keypoint order carries no structure
        inv = np.argsort(perm)
        keypoints[e, :, :k] = np.concatenate(kp, 1)[:, perm]
        object_id[e, :k] = np.asarray(oid)[perm]
        ln = [(int(inv[a]), int(inv[b])) for a, b in ln]
        for q, (a, b) in enumerate(ln):
            adjacency[e, a, b] = adjacency[e, b, a] = 1
            links[e, q] = (a, b)
        link_length[e, :, : len(ln)] = np.concatenate(ll, 1)
        n_keypoints[e] = k
    n_links = np.array([s[0] for s in specs], np.int16)
    structure = np.array([f"chain{s[0]}" for s in specs], dtype=object)
    substructure = np.array([f"chain{s[0]}_{'fork' if s[1] else 'plain'}" for s in specs], object)
    idx = rng.permutation(n)
    seen = {"train": idx[: n // 2], "val": idx[n // 2 : 3 * n // 4], "test": idx[3 * n // 4 :]}
    small = idx[n_links[idx] < 5]
    big = idx[n_links[idx] == 5]
    unseen = {
        "train": small[: 3 * len(small) // 4],
        "val": small[3 * len(small) // 4 :],
        "test": big,
    }
    tiny = {"train": idx, "val": idx, "test": idx}
    return Episodes(
        arrays={
            "keypoints": keypoints,
            "adjacency": adjacency,
            "n_keypoints": n_keypoints,
            "object_id": object_id,
            "structure": structure,
            "substructure": substructure,
            "n_links": n_links,
            "links": links,
            "link_length": link_length,
            "seed": np.arange(n, dtype=np.int64) + seed * 100_000,
        },
        splits={"seen": seen, "unseen": unseen, "tiny": tiny},
        attrs={
            "config": "synthetic: structure_learning.data.synthetic",
            "versions": "",
            "dim": dim,
            "motion": "planar" if dim == 2 else "spatial",
        },
    )


def write_synthetic_datasets(data_dir, n_per_family: int = 8, t: int = 50, seed: int = 0):
    """Write fixed.h5, dynamic.h5, multi_fixed.h5 and multi_dynamic.h5 into `data_dir`."""
    from pathlib import Path

    from arms.schema import write_episodes

    data_dir = Path(data_dir)
    out = {}
    for name, dynamic, objects in [
        ("fixed", False, 1),
        ("dynamic", True, 1),
        ("multi_fixed", False, 2),
        ("multi_dynamic", True, 2),
    ]:
        eps = synthetic_episodes(n_per_family, t, seed, dynamic, objects)
        out[name] = write_episodes(data_dir / f"{name}.h5", eps, overwrite=True)
    return out


# -- single keypoint arrays with known links, for tests and benchmarks -------------------------


def planar_chain(n_links: int = 3, t: int = 120, seed: int = 0, base=(0.0, 0.0)) -> np.ndarray:
    """A planar serial chain whose joints all turn by tens of degrees, on a drifting base (so
    no keypoint stands still): keypoints [T, n_links + 1, 2], linked in index order."""
    rng = np.random.default_rng(seed)
    time = np.linspace(0, 1, t)[:, None]
    lengths = rng.uniform(0.5, 1.0, n_links)
    freq = rng.integers(1, 4, n_links)
    phase = rng.uniform(0, 2 * np.pi, n_links)
    rel = 0.9 * np.sin(2 * np.pi * freq * time + phase) + rng.uniform(-1, 1, n_links)
    angles = np.cumsum(rel, axis=1)  # [T, n_links], absolute link angles
    steps = lengths * np.stack([np.cos(angles), np.sin(angles)], -1).transpose(0, 2, 1)
    pos = np.concatenate([np.zeros((t, 1, 2)), np.cumsum(steps.transpose(0, 2, 1), 1)], 1)
    drift = 0.3 * np.stack([np.sin(2 * np.pi * time[:, 0]), np.cos(3 * time[:, 0])], -1)
    return pos + np.asarray(base) + drift[:, None]


def chain_adjacency(n_links: int) -> np.ndarray:
    """[n_links + 1, n_links + 1] uint8: the links of `planar_chain(n_links)`."""
    a = np.zeros((n_links + 1, n_links + 1), np.uint8)
    i = np.arange(n_links)
    a[i, i + 1] = a[i + 1, i] = 1
    return a


def side_by_side_chains(
    k: int, t: int, seed: int = 0, per_chain: int | None = None, link_length=0.25
) -> np.ndarray:
    """K keypoints [T, K, 2] in chains of up to `per_chain` keypoints (all K in one chain by
    default), 3 units apart along x, in order (chain by chain, base first), their joints turning
    by sums of sinusoids; `link_length` is one length for every link, or a (low, high) range to
    draw each link's from. `side_by_side_adjacency` holds their links."""
    per_chain = per_chain or k
    rng = np.random.default_rng(seed)
    time_ = np.linspace(0, 1, t)[:, None]
    arms = []
    for a in range(int(np.ceil(k / per_chain))):
        n = min(per_chain, k - per_chain * a)
        rel = 0.8 * np.sin(2 * np.pi * rng.integers(1, 4, n - 1) * time_ + rng.uniform(0, 6, n - 1))
        ang = np.cumsum(rel, axis=1)
        if isinstance(link_length, (tuple, list)):
            lengths = rng.uniform(link_length[0], link_length[1], n - 1)[:, None]
        else:
            lengths = link_length
        steps = np.stack([np.cos(ang), np.sin(ang)], -1) * lengths
        pos = np.concatenate([np.zeros((t, 1, 2)), np.cumsum(steps, 1)], 1) + [3.0 * a, 0.0]
        arms.append(pos)
    return np.concatenate(arms, 1)


def side_by_side_adjacency(k: int, per_chain: int | None = None) -> np.ndarray:
    """[K, K] uint8: the links of `side_by_side_chains(k, t, per_chain=per_chain)`."""
    per_chain = per_chain or k
    a = np.zeros((k, k), np.uint8)
    i = np.arange(k - 1)
    i = i[(i + 1) % per_chain != 0]  # the last keypoint of a chain has no next one
    a[i, i + 1] = a[i + 1, i] = 1
    return a


def crowded_scene(
    k: int, t: int, seed: int = 0, per_chain: int = 10
) -> tuple[np.ndarray, np.ndarray]:
    """(keypoints [T, K, 2] float64, adjacency [K, K]) of K / per_chain side-by-side chains,
    keypoint order shuffled."""
    x = side_by_side_chains(k, t, seed=seed, per_chain=per_chain).astype(np.float32)
    a = side_by_side_adjacency(k, per_chain)
    order = np.random.default_rng(seed).permutation(k)
    return x[:, order].astype(np.float64), a[np.ix_(order, order)]


# -- scenes without structure, or of independent movers ---------------------------------------
#
# Each maker takes (k, t, dim, seed) and returns (keypoints [T, K, dim] float64, adjacency
# [K, K] uint8). Positions lie in a box of side about 2 (like the arms' bases), the keypoint
# order is shuffled (it carries no structure), and one seed gives one scene.


def _smooth(rng: np.random.Generator, t: int, shape: tuple, amplitude=(0.2, 0.6)) -> np.ndarray:
    """[T, *shape] smooth signals about 0: three sines per signal, 0.5-3 cycles in the clip."""
    time = np.arange(t) / t
    out = np.zeros((t,) + tuple(shape))
    for _ in range(3):
        amp = rng.uniform(*amplitude, size=shape) / 3
        freq = rng.uniform(0.5, 3.0, size=shape)
        phase = rng.uniform(0, 2 * np.pi, size=shape)
        out += amp * np.sin(2 * np.pi * freq * time.reshape((t,) + (1,) * len(shape)) + phase)
    return out


def _rotations(rng: np.random.Generator, t: int, dim: int) -> np.ndarray:
    """[T, dim, dim] a smoothly turning orientation: 2-D an angle, 3-D a rotation vector, each
    a random start plus smooth turns of 0.5-1.5 rad."""
    if dim == 2:
        a = rng.uniform(0, 2 * np.pi) + _smooth(rng, t, (), (0.5, 1.5))
        c, s = np.cos(a), np.sin(a)
        return np.stack([np.stack([c, -s], -1), np.stack([s, c], -1)], -2)
    v = rng.normal(size=3)
    v = rng.uniform(0, np.pi) * v / np.linalg.norm(v) + _smooth(rng, t, (3,), (0.5, 1.5))
    angle = np.linalg.norm(v, axis=-1)[:, None, None]
    n = v / np.maximum(angle[:, :, 0], 1e-12)
    cross = np.zeros((t, 3, 3))
    cross[:, 0, 1], cross[:, 0, 2], cross[:, 1, 2] = -n[:, 2], n[:, 1], -n[:, 0]
    cross = cross - cross.transpose(0, 2, 1)
    return np.eye(3) + np.sin(angle) * cross + (1 - np.cos(angle)) * (cross @ cross)


def _shuffled(rng, x: np.ndarray, adjacency: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    order = rng.permutation(x.shape[1])
    return x[:, order], adjacency[np.ix_(order, order)].astype(np.uint8)


def _check_dim(dim: int) -> None:
    if dim not in (2, 3):
        raise ValueError(f"dim must be 2 or 3; got {dim}")


def iid_noise_scene(k: int = 6, t: int = 200, dim: int = 2, seed: int = 0):
    """K keypoints drawn uniformly in the box anew in every frame: no structure at all."""
    _check_dim(dim)
    rng = np.random.default_rng(seed)
    return rng.uniform(-1, 1, size=(t, k, dim)), np.zeros((k, k), np.uint8)


def random_walks_scene(k: int = 6, t: int = 200, dim: int = 2, seed: int = 0, step=0.03):
    """K independent Gaussian random walks (`step` the std of one frame's step per axis)."""
    _check_dim(dim)
    rng = np.random.default_rng(seed)
    start = rng.uniform(-1, 1, size=(1, k, dim))
    steps = rng.normal(0.0, step, size=(t, k, dim))
    steps[0] = 0.0
    return start + np.cumsum(steps, axis=0), np.zeros((k, k), np.uint8)


def smooth_paths_scene(k: int = 6, t: int = 200, dim: int = 2, seed: int = 0):
    """K keypoints on independent smooth paths (three sines per axis, 0.5-3 cycles)."""
    _check_dim(dim)
    rng = np.random.default_rng(seed)
    start = rng.uniform(-1, 1, size=(1, k, dim))
    return start + _smooth(rng, t, (k, dim)), np.zeros((k, k), np.uint8)


def still_points_scene(k: int = 6, t: int = 200, dim: int = 2, seed: int = 0, jitter=0.01):
    """K points standing still, each frame jittered by Gaussian noise of std `jitter` times the
    box side (1 %: what a tracker adds to a still scene)."""
    _check_dim(dim)
    rng = np.random.default_rng(seed)
    start = rng.uniform(-1, 1, size=(1, k, dim))
    return start + rng.normal(0.0, 2.0 * jitter, size=(t, k, dim)), np.zeros((k, k), np.uint8)


def _rigid_bodies(rng, sizes: list[int], t: int, dim: int, reach=(0.2, 0.5)):
    """Bodies of `sizes` keypoints, each moving rigidly on its own (a smooth path and a smooth
    turn): keypoints [T, sum(sizes), dim] and adjacency with every pair of one body linked."""
    parts, k = [], sum(sizes)
    adjacency = np.zeros((k, k), np.uint8)
    first = 0
    for n in sizes:
        if n == 2:  # a bar: its two ends
            length = rng.uniform(*reach)
            shape = np.zeros((2, dim))
            shape[:, 0] = (-0.5 * length, 0.5 * length)
        else:  # points within `reach` of the body's centre, never closer than 0.1 to another
            while True:
                d = rng.normal(size=(n, dim))
                shape = d / np.linalg.norm(d, axis=1, keepdims=True) * rng.uniform(*reach, (n, 1))
                gaps = np.linalg.norm(shape[:, None] - shape[None], axis=-1)
                if n < 2 or gaps[np.triu_indices(n, 1)].min() > 0.1:
                    break
        centre = rng.uniform(-1, 1, size=dim) + _smooth(rng, t, (dim,))
        parts.append(centre[:, None] + np.einsum("tab,nb->tna", _rotations(rng, t, dim), shape))
        block = slice(first, first + n)
        adjacency[block, block] = 1
        first += n
    np.fill_diagonal(adjacency, 0)
    return np.concatenate(parts, axis=1), adjacency


def rigid_bars_scene(k: int = 6, t: int = 200, dim: int = 2, seed: int = 0):
    """K // 2 rigid bars (two keypoints 0.2-0.5 apart, one link each) moving independently,
    each on a smooth path, turning smoothly; an odd K adds one single keypoint."""
    _check_dim(dim)
    rng = np.random.default_rng(seed)
    x, a = _rigid_bodies(rng, [2] * (k // 2) + [1] * (k % 2), t, dim)
    return _shuffled(rng, x, a)


def rigid_bodies_scene(k: int = 6, t: int = 200, dim: int = 2, seed: int = 0, sizes=(2, 3)):
    """Independent small rigid bodies of `sizes` keypoints (drawn in turn; the last one
    shortened to fit K, so a single keypoint may be left), each moving on its own. A body is
    one part: every pair of its keypoints counts as linked."""
    _check_dim(dim)
    rng = np.random.default_rng(seed)
    body_sizes, left = [], k
    while left > 0:
        n = min(int(rng.choice(sizes)), left)
        body_sizes.append(n)
        left -= n
    x, a = _rigid_bodies(rng, body_sizes, t, dim)
    return _shuffled(rng, x, a)


def single_keypoints_scene(k: int = 6, t: int = 200, dim: int = 2, seed: int = 0):
    """K keypoints that each move as one joint of an arm (`synthetic_episodes`' chains of 3-5
    links) of their own, the rest of every arm unseen: arm-like motion with no structure."""
    _check_dim(dim)
    rng = np.random.default_rng(seed)
    points = []
    for _ in range(k):
        joints, _, _ = _arm(rng, int(rng.integers(3, 6)), False, t, False, dim)
        points.append(joints[:, rng.integers(1, joints.shape[1])])
    return np.stack(points, axis=1), np.zeros((k, k), np.uint8)


#: the scene makers by name: no structure first, then independent rigid movers
STRUCTURELESS_SCENES = {
    "iid_noise": iid_noise_scene,
    "random_walks": random_walks_scene,
    "smooth_paths": smooth_paths_scene,
    "still_points": still_points_scene,
    "single_keypoints": single_keypoints_scene,
    "rigid_bars": rigid_bars_scene,
    "rigid_bodies": rigid_bodies_scene,
}


def structureless_scenes(
    kind: str, n: int = 20, k: int = 6, t: int = 200, dim: int = 2, seed: int = 0
) -> tuple[np.ndarray, np.ndarray]:
    """`n` scenes of one kind of `STRUCTURELESS_SCENES`, scene i from seed [seed, i]:
    (keypoints [n, T, K, dim], adjacency [n, K, K])."""
    if kind not in STRUCTURELESS_SCENES:
        raise ValueError(f"unknown scene kind '{kind}' (known: {', '.join(STRUCTURELESS_SCENES)})")
    make = STRUCTURELESS_SCENES[kind]
    scenes = [make(k=k, t=t, dim=dim, seed=[seed, i]) for i in range(n)]
    return np.stack([s[0] for s in scenes]), np.stack([s[1] for s in scenes])


def structureless_episodes(
    n_per_kind: int = 200, t: int = 200, dim: int = 2, seed: int = 0, k=(3, 12), kinds=None
) -> Episodes:
    """A dataset file's episodes of the `STRUCTURELESS_SCENES` (no structure, or independent
    small rigid bodies whose pairs are all linked; only `kinds` where given), `n_per_kind` of
    each kind with K uniform in `k`, each scene scaled by a random size (0.2-5) and moved,
    splits seen and unseen alike (one random 80/10/10 cut: the kinds have no topology to hold
    out)."""
    rng = np.random.default_rng([seed, 0x5CE])
    scenes = []
    for kind, make in STRUCTURELESS_SCENES.items():
        if kinds is not None and kind not in kinds:
            continue
        for i in range(n_per_kind):
            kk = int(rng.integers(k[0], k[1] + 1))
            x, a = make(k=kk, t=t, dim=dim, seed=[seed, i, len(scenes)])
            x = x * rng.uniform(0.2, 5.0) + rng.uniform(-2.0, 2.0, size=dim)
            scenes.append((kind, x.astype(np.float32), a))
    n, k_max = len(scenes), max(s[1].shape[1] for s in scenes)
    pairs = [np.argwhere(np.triu(a, 1)) for _, _, a in scenes]
    e_max = max(1, max(len(p) for p in pairs))
    keypoints, adjacency, object_id, links, link_length, n_keypoints = _padded_arrays(
        n, t, k_max, e_max, dim
    )
    for e, ((_, x, a), p) in enumerate(zip(scenes, pairs)):
        kk = x.shape[1]
        keypoints[e, :, :kk] = x
        adjacency[e, :kk, :kk] = a
        n_keypoints[e] = kk
        object_id[e, :kk] = _components(a)
        links[e, : len(p)] = p
        if len(p):
            link_length[e, :, : len(p)] = np.linalg.norm(x[:, p[:, 0]] - x[:, p[:, 1]], axis=-1)
    idx = rng.permutation(n)
    cut = {"train": idx[: 8 * n // 10], "val": idx[8 * n // 10 : 9 * n // 10],
           "test": idx[9 * n // 10 :]}  # fmt: skip
    kinds = np.array([s[0] for s in scenes], dtype=object)
    return Episodes(
        arrays={
            "keypoints": keypoints,
            "adjacency": adjacency,
            "n_keypoints": n_keypoints,
            "object_id": object_id,
            "structure": kinds,
            "substructure": kinds,
            "n_links": np.array([len(p) for p in pairs], np.int16),
            "links": links,
            "link_length": link_length,
            "seed": np.arange(n, dtype=np.int64) + seed * 100_000,
        },
        splits={"seen": cut, "unseen": cut},
        attrs={
            "config": f"structureless scenes: structure_learning.data.synthetic, seed {seed}",
            "versions": "",
            "dim": dim,
            "motion": "planar" if dim == 2 else "spatial",
        },
    )


def _components(adjacency: np.ndarray) -> np.ndarray:
    """Object id of every keypoint: the connected parts of the adjacency."""
    from scipy.sparse.csgraph import connected_components

    return connected_components(adjacency, directed=False)[1].astype(np.int16)


def main(argv=None) -> int:
    """`python -m structure_learning.data.synthetic OUT.h5 [--dim 2|3] [--per-kind N]
    [--seed S] [--kinds KIND ...]`: a dataset file of structureless scenes
    (`structureless_episodes`), of every kind of STRUCTURELESS_SCENES or of those named."""
    import argparse
    import sys

    from arms.schema import write_episodes

    ap = argparse.ArgumentParser(prog="python -m structure_learning.data.synthetic")
    ap.add_argument("out")
    ap.add_argument("--dim", type=int, default=2, choices=(2, 3))
    ap.add_argument("--per-kind", type=int, default=200)
    ap.add_argument("--frames", type=int, default=200)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--kinds", nargs="+", default=None, metavar="KIND")
    args = ap.parse_args(argv)
    if args.per_kind < 1 or args.frames < 16:
        print("error: --per-kind must be at least 1 and --frames at least 16", file=sys.stderr)
        return 2
    unknown = sorted(set(args.kinds or ()) - set(STRUCTURELESS_SCENES))
    if unknown:
        known = ", ".join(STRUCTURELESS_SCENES)
        print(f"error: unknown scene kind {', '.join(unknown)} (known: {known})", file=sys.stderr)
        return 2
    eps = structureless_episodes(args.per_kind, args.frames, args.dim, args.seed, kinds=args.kinds)
    print(f"wrote {write_episodes(args.out, eps, overwrite=True)}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
