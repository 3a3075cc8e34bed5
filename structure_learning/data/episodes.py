"""Dataset files -> per-episode feature tensors, and the errors people see for bad input.

Besides the generator's files (`arms.schema`), training reads people's own labelled tracks
(docs/own_data.md): an NPZ archive or an HDF5 file with `keypoints` [N, T, K, D] (or one
episode [T, K, D]) and `adjacency` [N, K, K] (or one [K, K] for every episode), optional
`n_keypoints` [N] and `splits/<name>/<train|val|test>` index arrays; `labelled_episodes`
derives the rest of the schema's arrays from them, and a file without splits has `random`.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch

from arms.schema import (
    ARRAYS,
    SPLIT_PARTS,
    Episodes,
    SchemaError,
    read_arrays,
    read_episodes,
    schema_version,
)
from structure_learning.data.corruption import fill_missing
from structure_learning.features import cached_episode_features, feature_config, fit_ranges
from structure_learning.pairs import pairs_within, valid_keypoints

#: the command that makes each dataset file, for the missing-file message
MAKE_COMMAND = {
    "fixed.h5": "make dataset (or: python -m arms dataset=fixed)",
    "dynamic.h5": "make dataset (or: python -m arms dataset=dynamic)",
    "multi_fixed.h5": "make dataset (or: python -m arms dataset=multi_fixed)",
    "multi_dynamic.h5": "make dataset (or: python -m arms dataset=multi_dynamic)",
}


log = logging.getLogger(__name__)

#: the split a labelled file without splits of its own gets: its episodes shuffled with a fixed
#: seed (the same split in every run and for every training seed), then 80/10/10 %
RANDOM_SPLIT = "random"
RANDOM_SPLIT_SEED = 0
RANDOM_SPLIT_FRACTIONS = (0.8, 0.1, 0.1)

_ZIP_MAGICS = (b"PK\x03\x04", b"PK\x05\x06")
_HDF5_MAGIC = b"\x89HDF\r\n\x1a\n"


class DataError(ValueError):
    """Input data the pipeline cannot use; the message is one line for people."""


def load_episodes(path: str | Path) -> Episodes:
    """Read a dataset file: one of the generator's (`arms.schema`), or people's own labelled
    tracks (an NPZ archive, or an HDF5 file without `schema_version`: `labelled_episodes`).
    A missing file, a bad schema or a file lacking what training needs is a one-line
    DataError."""
    path = Path(path)
    if not path.is_file():
        make = MAKE_COMMAND.get(path.name, "make dataset")
        raise DataError(f"dataset file {path} does not exist; make it with `{make}`")
    with open(path, "rb") as f:
        head = f.read(8)
    try:
        if head[:4] in _ZIP_MAGICS:
            arrays, splits = _read_npz(path)
            return labelled_episodes(arrays, splits, path.name)
        if head != _HDF5_MAGIC:
            raise DataError(
                f"{path} is neither an NPZ archive (numpy.savez) nor an HDF5 file; "
                "docs/own_data.md says what a training file holds"
            )
        if schema_version(path) is None:
            own = read_arrays(path)
            return labelled_episodes(own.arrays, own.splits, path.name)
        return read_episodes(path)
    except SchemaError as err:
        raise DataError(str(err)) from None


def _read_npz(path: Path) -> tuple[dict[str, np.ndarray], dict[str, dict[str, np.ndarray]]]:
    """The arrays of an NPZ archive (no pickled objects: allow_pickle=False) and its splits,
    the arrays named `splits/<name>/<part>`."""
    arrays: dict[str, np.ndarray] = {}
    splits: dict[str, dict[str, np.ndarray]] = {}
    try:
        with np.load(path, allow_pickle=False) as z:
            for name in z.files:
                parts = name.split("/")
                if len(parts) == 3 and parts[0] == "splits":
                    splits.setdefault(parts[1], {})[parts[2]] = z[name]
                else:
                    arrays[name] = z[name]
    except ValueError:  # an array of Python objects, which is never unpickled
        raise DataError(
            f"{path} holds an array of Python objects, which is never loaded; save numbers "
            "(and strings as numpy str arrays)"
        ) from None
    except (OSError, EOFError) as err:
        raise DataError(f"{path} is not a readable NPZ archive ({err})") from None
    return arrays, splits


def labelled_episodes(
    arrays: dict[str, np.ndarray], splits: dict[str, dict[str, np.ndarray]], source: str
) -> Episodes:
    """The schema's episodes (arms.schema) from people's own labelled tracks (`source` names
    the file in messages and is the default family name).

    Needs `keypoints` [N, T, K, D] (D = 2 or 3; one episode [T, K, D]) and `adjacency`
    [N, K, K] or [K, K] (0/1, symmetric). Optional: `n_keypoints` [N] (default: up to the last
    keypoint slot with a position; keypoints and links beyond it are padding), `structure` and
    `substructure` [N] str (default: the file's name). Derived: `object_id` (the connected
    parts of each episode's links), `links`, `n_links` (those of the largest part),
    `link_length` (per frame, from the keypoints), `seed` (the episode's index). Other arrays
    of the file are left out. One-line DataError for anything missing or inconsistent."""
    stem = Path(source).stem
    if "keypoints" not in arrays:
        held = ", ".join(sorted(arrays)) or "nothing"
        raise DataError(f"{source} has no array 'keypoints' [N, T, K, D] (it holds: {held})")
    kp = np.asarray(arrays["keypoints"])
    if kp.ndim == 3:
        kp = kp[None]
    if kp.ndim != 4 or kp.shape[-1] not in (2, 3) or kp.dtype.kind not in "fiu":
        raise DataError(
            f"{source}: 'keypoints' has shape {kp.shape} ({kp.dtype}); expected numbers "
            "[N, T, K, D] or [T, K, D] with D = 2 (x, y) or 3 (x, y, z)"
        )
    n, t, k, dim = kp.shape
    if n == 0 or k < 2 or t < 2:
        raise DataError(f"{source}: 'keypoints' has shape {kp.shape}; needs episodes of >= 2 "
                        "frames and >= 2 keypoints")  # fmt: skip
    if "adjacency" not in arrays:
        raise DataError(
            f"{source} has no array 'adjacency' [N, K, K] (or [K, K]): training needs the "
            "true links of every episode"
        )
    adj = np.asarray(arrays["adjacency"])
    if adj.shape == (k, k):
        adj = np.broadcast_to(adj, (n, k, k))
    if adj.shape != (n, k, k):
        raise DataError(
            f"{source}: 'adjacency' has shape {adj.shape}; expected [{n}, {k}, {k}] or "
            f"[{k}, {k}] for keypoints {kp.shape}"
        )
    if adj.dtype.kind not in "biuf" or not np.isin(adj, (0, 1)).all():
        raise DataError(f"{source}: 'adjacency' must hold 0 (no link) and 1 (link) only")
    adj = adj.astype(np.uint8)
    bad = np.flatnonzero((adj != adj.transpose(0, 2, 1)).any(axis=(1, 2)))
    if len(bad):
        raise DataError(f"{source}: 'adjacency' of episode {bad[0]} is not symmetric")
    adj = adj * (1 - np.eye(k, dtype=np.uint8))  # a keypoint is not linked to itself
    kp = kp.astype(np.float32)  # a copy: padding is set below
    if "n_keypoints" in arrays:
        n_kp = np.asarray(arrays["n_keypoints"]).reshape(-1)
        if n_kp.shape != (n,) or n_kp.dtype.kind not in "iu":
            raise DataError(f"{source}: 'n_keypoints' must be {n} integers, one per episode")
    else:
        seen = np.isfinite(kp).any(axis=(1, 3))  # [N, K]: slots with a position
        n_kp = np.where(seen.any(axis=1), k - np.argmax(seen[:, ::-1], axis=1), 0)
    n_kp = n_kp.astype(np.int64)
    bad = np.flatnonzero((n_kp < 2) | (n_kp > k))
    if len(bad):
        raise DataError(
            f"{source}: episode {bad[0]} has {n_kp[bad[0]]} keypoints; each needs 2 to {k}"
        )
    inside = np.arange(k)[None, :] < n_kp[:, None]  # [N, K]
    pad_links = (adj.astype(bool) & ~(inside[:, :, None] & inside[:, None, :])).any(axis=(1, 2))
    if pad_links.any():
        e = int(np.flatnonzero(pad_links)[0])
        raise DataError(
            f"{source}: 'adjacency' of episode {e} links a keypoint beyond its n_keypoints "
            f"{n_kp[e]}"
        )
    kp[~np.broadcast_to(inside[:, None, :, None], kp.shape)] = np.nan
    out = {"keypoints": kp, "adjacency": adj, "n_keypoints": n_kp.astype(np.int16)}
    out.update(_links_of(kp, adj, n_kp))
    for name in ("structure", "substructure"):
        given = arrays.get(name, arrays.get("structure"))
        if given is None:
            given = np.full(n, stem)
        given = np.asarray(given).reshape(-1)
        if given.shape != (n,):
            raise DataError(f"{source}: '{name}' must be {n} names, one per episode")
        out[name] = np.array([str(x) for x in given], dtype=object)
    out["seed"] = np.arange(n, dtype=np.int64)
    own = {}
    for name, parts in splits.items():
        missing = [p for p in SPLIT_PARTS if p not in parts]
        if missing:
            raise DataError(f"{source}: split '{name}' has no part {missing[0]}")
        own[name] = {p: np.asarray(parts[p], dtype=np.int64).reshape(-1) for p in SPLIT_PARTS}
    motion = "planar" if dim == 2 else "spatial"
    return Episodes(
        arrays={name: out[name] for name in ARRAYS},
        splits=own,
        attrs={"dim": dim, "motion": motion, "source": "labelled tracks", "config": ""},
    )


def _links_of(kp: np.ndarray, adj: np.ndarray, n_kp: np.ndarray) -> dict[str, np.ndarray]:
    """object_id [N, K] (connected parts, -1 in padding), links [N, E_max, 2] (i < j, -1 in
    padding), n_links [N] (of the largest part) and link_length [N, T, E_max] (NaN in padding)
    of episodes with keypoints kp [N, T, K, D] and links adj [N, K, K]."""
    from scipy.sparse.csgraph import connected_components

    n, t, k, _ = kp.shape
    i, j = np.triu_indices(k, 1)
    pairs = [np.stack([i, j], 1)[adj[e, i, j] > 0] for e in range(n)]
    e_max = max(1, max(len(p) for p in pairs))
    object_id = np.full((n, k), -1, np.int16)
    links = np.full((n, e_max, 2), -1, np.int16)
    n_links = np.zeros(n, np.int16)
    link_length = np.full((n, t, e_max), np.nan, np.float32)
    for e, p in enumerate(pairs):
        m = int(n_kp[e])
        _, parts = connected_components(adj[e, :m, :m], directed=False)
        object_id[e, :m] = parts
        links[e, : len(p)] = p
        if len(p):
            largest = np.argmax(np.bincount(parts))
            n_links[e] = int((parts[p[:, 0]] == largest).sum())
            link_length[e, :, : len(p)] = np.linalg.norm(
                kp[e][:, p[:, 0]] - kp[e][:, p[:, 1]], axis=-1
            )
    return {"object_id": object_id, "links": links, "n_links": n_links, "link_length": link_length}


@dataclass
class EpisodeTensors:
    """All episodes of a file as tensors (K = K_max, F = frequency bins).

    xy, jerk: float32 [N, K, T, 2]; psd: float32 [N, K, F, 2]; valid: bool [N, K];
    adjacency: uint8 [N, K, K]; n_keypoints: int64 [N]; keypoints: float32 [N, K, T_raw, 2],
    the raw positions at full frame rate (NaN in padding), for models that read geometry.
    """

    xy: torch.Tensor
    jerk: torch.Tensor
    psd: torch.Tensor
    valid: torch.Tensor
    adjacency: torch.Tensor
    n_keypoints: torch.Tensor
    keypoints: torch.Tensor | None = None

    @property
    def k_max(self) -> int:
        return int(self.xy.shape[1])


def _gaps_filled(keypoints: np.ndarray, n_keypoints: np.ndarray) -> np.ndarray:
    """keypoints [N, T, K, 2] with NaN gaps inside the valid keypoints interpolated in time
    (the array itself where there are none)."""
    inside = valid_keypoints(n_keypoints, keypoints.shape[2])[:, None, :, None]
    if np.isnan(np.where(inside, keypoints, 0)).any():
        return fill_missing(keypoints, n_keypoints)
    return keypoints


def episode_tensors(episodes: Episodes, features=None, path=None) -> EpisodeTensors:
    """Features of every episode (computed once, cached by content and config) as tensors."""
    n_kp = np.asarray(episodes["n_keypoints"], dtype=np.int64)
    raw = episodes["keypoints"]
    k = raw.shape[2]
    try:
        # missing positions (NaN inside the valid keypoints) stay NaN in `keypoints`; the
        # features are computed from a copy with the gaps interpolated in time
        feats = cached_episode_features(
            _gaps_filled(raw, n_kp), n_kp, feature_config(features), path
        )
    except ValueError as err:
        raise DataError(str(err)) from None
    return EpisodeTensors(
        xy=torch.from_numpy(feats["xy"]),
        jerk=torch.from_numpy(feats["jerk"]),
        psd=torch.from_numpy(feats["psd"]),
        valid=torch.from_numpy(valid_keypoints(n_kp, k)),
        adjacency=torch.from_numpy(np.asarray(episodes["adjacency"], dtype=np.uint8)),
        n_keypoints=torch.from_numpy(n_kp),
        keypoints=torch.from_numpy(
            np.ascontiguousarray(np.asarray(raw, dtype=np.float32).swapaxes(1, 2))
        ),
    )


def fit_feature_ranges(episodes: Episodes, parts: dict[str, np.ndarray], features) -> dict:
    """`features` with the ranges of `scaling: dataset` fitted on the training part (as they
    are when the scaling is another, or the ranges are given)."""
    config = feature_config(features)
    if config.scaling != "dataset" or config.fitted_ranges is not None:
        return dict(features or {})
    train = parts.get("train", np.zeros(0, dtype=np.int64))
    if len(train) == 0:
        raise DataError(
            "this split has no training part to fit the ranges of features.scaling=dataset on; "
            "it is for checkpoint=<file> runs, whose checkpoint carries them"
        )
    n_kp = np.asarray(episodes["n_keypoints"], dtype=np.int64)[train]
    try:
        ranges = fit_ranges(_gaps_filled(episodes["keypoints"][train], n_kp), n_kp, config)
    except ValueError as err:
        raise DataError(str(err)) from None
    return {**dict(features or {}), "fitted_ranges": ranges}


def pair_counts(n_keypoints, parts: dict[str, np.ndarray]) -> dict[str, int]:
    """Unordered keypoint pairs in each part: sum of n (n - 1) / 2 over its episodes."""
    n = np.asarray(n_keypoints, dtype=np.int64)
    return {p: int((n[idx] * (n[idx] - 1) // 2).sum()) for p, idx in parts.items()}


#: the pseudo-split that tests on every episode of a file (to evaluate a trained checkpoint)
ALL = "all"


def random_split(n: int) -> dict[str, np.ndarray]:
    """Split `random` of n episodes: shuffled with RANDOM_SPLIT_SEED, then 80/10/10 % (at
    least one episode in val and in test); DataError for fewer than 3 episodes."""
    if n < 3:
        raise DataError(
            f"a file of {n} episode{'s' * (n != 1)} cannot be split into train, val and test; "
            "give more episodes (cut long recordings into clips) or splits of its own"
        )
    order = np.random.default_rng(RANDOM_SPLIT_SEED).permutation(n)
    n_val = max(1, round(RANDOM_SPLIT_FRACTIONS[1] * n))
    n_test = max(1, round(RANDOM_SPLIT_FRACTIONS[2] * n))
    n_train = n - n_val - n_test
    cuts = {"train": order[:n_train], "val": order[n_train : n_train + n_val]}
    cuts["test"] = order[n_train + n_val :]
    return {p: np.sort(idx).astype(np.int64) for p, idx in cuts.items()}


def split_indices(episodes: Episodes, split: str) -> dict[str, np.ndarray]:
    """Episode indices of train, val and test of `split`; one-line DataError if unusable.
    Split `all`: every episode in test, train and val empty. A file without splits of its own
    (people's labelled tracks) has `random` (`random_split`), which stands in for any split
    it is asked for, with a note in the log."""
    if split == ALL:
        empty = np.zeros(0, dtype=np.int64)
        return {"train": empty, "val": empty, "test": np.arange(len(episodes), dtype=np.int64)}
    if not episodes.splits:
        if split != RANDOM_SPLIT:
            log.warning(
                "the file has no splits of its own: split '%s' is split '%s' (%d/%d/%d %% of "
                "its episodes, seed %d)", split, RANDOM_SPLIT,
                *(round(100 * f) for f in RANDOM_SPLIT_FRACTIONS), RANDOM_SPLIT_SEED,
            )  # fmt: skip
        episodes = Episodes(episodes.arrays, {RANDOM_SPLIT: random_split(len(episodes))})
        split = RANDOM_SPLIT
    try:
        parts = {
            part: np.asarray(episodes.split(split, part), dtype=np.int64) for part in SPLIT_PARTS
        }
    except SchemaError as err:
        raise DataError(str(err)) from None
    n = len(episodes)
    for part, idx in parts.items():
        if len(idx) and (idx.min() < 0 or idx.max() >= n):
            raise DataError(f"split '{split}/{part}' indexes episodes outside 0..{n - 1}")
        if part != "val" and len(idx) == 0:
            raise DataError(f"split '{split}' has no {part} episodes")
    if len(parts["val"]) == 0:
        raise DataError(f"split '{split}' has no val episodes; early stopping needs them")
    return parts


def pair_triples(n_keypoints: torch.Tensor, episodes: np.ndarray) -> torch.Tensor:
    """Every unordered pair (i < j) of the given episodes: int64 [P, 3] rows (episode, i, j)."""
    k = int(n_keypoints.max()) if len(n_keypoints) else 0
    i, j = torch.triu_indices(k, k, offset=1)  # all pairs of K_max slots, i < j
    ep = torch.as_tensor(episodes, dtype=torch.int64)
    n = n_keypoints[ep]  # [E]
    keep = pairs_within(n, i, j)  # [E, P_max]: pairs inside each episode's valid block
    e_idx, p_idx = keep.nonzero(as_tuple=True)
    return torch.stack([ep[e_idx], i[p_idx], j[p_idx]], dim=1)
