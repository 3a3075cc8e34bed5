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
    keypoints = np.full((n, t, k_max, dim), np.nan, np.float32)
    adjacency = np.zeros((n, k_max, k_max), np.uint8)
    object_id = np.full((n, k_max), -1, np.int16)
    links = np.full((n, e_max, 2), -1, np.int16)
    link_length = np.full((n, t, e_max), np.nan, np.float32)
    n_keypoints = np.zeros(n, np.int16)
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
