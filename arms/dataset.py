"""Datasets: the plan of episodes, their generation over cores and shards, splits, merge.

`generate_dataset(cfg)` writes one HDF5 file (see `arms.schema`). Episode i of a config is
always the same: its scene and seed come from the plan (config and seed alone), and its arrays
from `arms.episodes.generate`, whatever the worker count, chunking or sharding. Finished chunks
are kept in `.<out>.parts/` until the file is written, so a killed run resumes where it was.
"""

from __future__ import annotations

import hashlib
import importlib.metadata
import multiprocessing as mp
import os
import shutil
import sys
import tempfile
import zlib
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import yaml
from omegaconf import DictConfig, OmegaConf

from arms import body_episodes
from arms.bodies import BODY_FAMILIES, BODY_LINK_TYPES, DEFAULT_SIZES
from arms.build import BASE_JOINTS
from arms.camera import VIEW_FIELDS
from arms.episodes import Episode, Settings, Task, generate, parse_substructure, scene_names
from arms.families import (
    LINK_TYPES,
    REGISTRY,
    blueprint,
    draw_dimensions,
    family_from_config,
    get_family,
)
from arms.graphs import find_isomorphic_pair
from arms.motion import DRIVES, SLIDE_CYCLES, SLIDE_LAWS
from arms.schema import SPLIT_PARTS, Episodes, read_episodes, write_episodes

# how an arm's sizes are drawn: for every episode, or once per family and sub-structure
DIMENSIONS = ("episode", "substructure")
#: the shortest episode of bodies (T / fps): a slow gait's cycle is about 2 s
BODY_MIN_SECONDS = 2.0

#: config keys that change how a file is made, never what is in it
RUN_KEYS = (
    "out",
    "overwrite",
    "workers",
    "shard",
    "chunk_size",
    "batch",
    "progress",
    "paths",
    "hydra",
)


class UserError(ValueError):
    """Bad input; the message is one line for people (the CLI exits with code 2)."""


# --------------------------------------------------------------------------------------------
# config


def content_config(cfg: DictConfig | dict) -> dict:
    """The part of the config that determines the file's content (stored in attrs['config']).

    A camera that is off is left out, so such a file's config is that of a file made before
    the camera option existed; so are `max_joint_range: null`, `motion_scale: 1`,
    `slide_law: sine`, `drive: track`, `dimensions: episode`, `start_yaw: null` and
    `slide_cycles` where it is [1, 2] or no slide reads it.
    """
    d = OmegaConf.to_container(cfg, resolve=True) if isinstance(cfg, DictConfig) else dict(cfg)
    if not (d.get("camera") or {}).get("enabled", False):
        d.pop("camera", None)
    if d.get("max_joint_range", None) is None:  # at their defaults: the config of before
        d.pop("max_joint_range", None)
    if float(d.get("motion_scale", 1.0)) == 1.0:
        d.pop("motion_scale", None)
    # the periods matter to sine slides only; [1, 2] were those of every file before the key
    slow = "slide_cycles" in d and [float(x) for x in d["slide_cycles"]] == [1.0, 2.0]
    if slow or d.get("slide_law", "sine") != "sine" or not _dynamic(d):
        d.pop("slide_cycles", None)
    if d.get("slide_law", "sine") == "sine":
        d.pop("slide_law", None)
    if d.get("drive", "track") == "track":
        d.pop("drive", None)
    if d.get("dimensions", "episode") == "episode":
        d.pop("dimensions", None)
    if d.get("start_yaw", None) is None:
        d.pop("start_yaw", None)
    return {k: v for k, v in d.items() if k not in RUN_KEYS}


def _dynamic(d: dict) -> bool:
    return (d.get("dataset") or {}).get("kinematics") == "dynamic"


def register_extra_families(cfg) -> None:
    for name, entry in (cfg["dataset"].get("extra_families") or {}).items():
        try:
            REGISTRY[name] = family_from_config(name, dict(entry))
        except (KeyError, ValueError, TypeError) as err:
            raise UserError(f"dataset.extra_families.{name}: {err}") from None


def validate(cfg) -> None:
    """Raise UserError (one line) on impossible values."""
    ds = cfg["dataset"]
    register_extra_families(cfg)
    if int(cfg["T"]) < 16:
        raise UserError(f"T={cfg['T']} is too short; an episode needs at least 16 frames")
    if int(cfg["episodes_per_structure"]) < 1:
        raise UserError(
            f"episodes_per_structure={cfg['episodes_per_structure']}; it must be at least 1"
        )
    lo, hi = float(cfg["link_length"]["min"]), float(cfg["link_length"]["max"])
    if lo <= 0 or hi <= 0:
        raise UserError(f"link_length min={lo} max={hi}: link lengths must be positive")
    if hi < lo:
        raise UserError(f"link_length max={hi} is below min={lo}")
    if float(cfg["fps"]) <= 0:
        raise UserError(f"fps={cfg['fps']} must be positive")
    if int(cfg.get("workers", 0)) < 0:
        raise UserError(f"workers={cfg['workers']} must be 0 (all cores) or more")
    if int(cfg.get("chunk_size", 100)) < 1 or int(cfg.get("batch", 100)) < 1:
        raise UserError("chunk_size and batch must be at least 1")
    if float(cfg["min_joint_range"]) < 0 or float(cfg["max_ik_error"]) <= 0:
        raise UserError("min_joint_range must be >= 0 and max_ik_error > 0")
    low, high, scale = _joint_motion(cfg)
    if high is not None and high < low:
        raise UserError(f"max_joint_range={high} is below min_joint_range={low}")
    if not scale > 0:
        raise UserError(f"motion_scale={scale} must be positive")
    if str(cfg.get("dimensions", "episode")) not in DIMENSIONS:
        raise UserError(f"dimensions={cfg['dimensions']}; use one of {', '.join(DIMENSIONS)}")
    yaw0 = cfg.get("start_yaw")
    if yaw0 is not None and (isinstance(yaw0, bool) or not isinstance(yaw0, (int, float))):
        raise UserError(f"start_yaw={cfg['start_yaw']}; use null (uniform) or an angle in rad")
    if not isinstance(cfg.get("free_base", False), bool):
        raise UserError(f"free_base={cfg['free_base']}; use true or false")
    amp, yaw = _base_motion(cfg)
    if amp < 0 or yaw < 0:
        raise UserError(f"base_motion amplitude={amp} yaw={yaw}: both must be >= 0")
    _slide_cycles(cfg)
    if str(cfg.get("slide_law", "sine")) not in SLIDE_LAWS:
        raise UserError(f"slide_law={cfg['slide_law']}; use one of {', '.join(SLIDE_LAWS)}")
    if str(cfg.get("drive", "track")) not in DRIVES:
        raise UserError(f"drive={cfg['drive']}; use one of {', '.join(DRIVES)}")
    if ds["kinematics"] not in ("fixed", "dynamic"):
        raise UserError(f"dataset.kinematics='{ds['kinematics']}'; use fixed or dynamic")
    if int(ds["n_objects"]) < 1:
        raise UserError(f"dataset.n_objects={ds['n_objects']} must be at least 1")
    if not ds["families"]:
        raise UserError("dataset.families is empty")
    for f in ds["families"]:
        if f not in REGISTRY and f not in BODY_FAMILIES:
            raise UserError(f"unknown family '{f}' in dataset.families; `python -m arms list`")
    if any(f in BODY_FAMILIES for f in ds["families"]):
        _validate_bodies(cfg)
    elif len({get_family(f).spatial for f in ds["families"]}) > 1:
        raise UserError("dataset.families mixes planar and spatial families; use one kind per file")
    for f in ds.get("unseen_test_families") or []:  # (one not in this file tests nothing)
        if f not in REGISTRY and f not in BODY_FAMILIES:
            raise UserError(f"dataset.unseen_test_families: unknown family '{f}'")
    if cfg.get("shard") is not None:
        parse_shard(cfg["shard"])
    camera_ranges(cfg)


def _validate_bodies(cfg) -> None:
    """Bodies (arms.bodies): one per episode, rigid, posed by their gait; the arms' options
    that have no meaning for them are refused rather than ignored."""
    ds = cfg["dataset"]
    if not all(f in BODY_FAMILIES for f in ds["families"]):
        raise UserError(
            f"dataset.families mixes bodies ({', '.join(BODY_FAMILIES)}) and arms; "
            "use one kind per file"
        )
    seconds = int(cfg["T"]) / float(cfg["fps"])
    if seconds < BODY_MIN_SECONDS:
        raise UserError(
            f"T={cfg['T']} at fps={cfg['fps']} is {seconds:.2f} s; a body's gait needs at least "
            f"{BODY_MIN_SECONDS:g} s"
        )
    if ds["kinematics"] != "fixed":
        raise UserError(f"dataset.kinematics={ds['kinematics']}: bodies are rigid; use fixed")
    if int(ds["n_objects"]) != 1:
        raise UserError(f"dataset.n_objects={ds['n_objects']}: an episode holds one body; use 1")
    if bool(cfg.get("free_base", False)):
        raise UserError("free_base=true: a body's root is always free; leave it false")
    if str(cfg.get("drive", "track")) != "track":
        raise UserError(f"drive={cfg['drive']}: bodies follow their gait; leave drive at track")
    if str(cfg.get("dimensions", "episode")) != "episode":
        raise UserError(f"dimensions={cfg['dimensions']}: bodies draw their sizes per episode")
    if cfg.get("max_joint_range") is not None:
        raise UserError("max_joint_range: bodies take no upper limit; leave it null")
    _body_sizes(cfg)
    jitter = float(ds.get("proportions", 0.1))
    if not 0 <= jitter < 0.5:
        raise UserError(f"dataset.proportions={jitter}: use a fraction in [0, 0.5)")
    for name, share in _body_shares(ds).items():
        if not 0 <= share <= 1:
            raise UserError(f"dataset.{name}={share}: use a probability in [0, 1]")


#: the `dataset.*` options of bodies that are shares of the people (`BodySettings` fields)
BODY_SHARES = (
    "reach_probability",
    "still_girdle",
    "big_moves",
    "still_trunk",
    "low_thorax",
    "high_pelvis",
)


def _body_shares(ds) -> dict[str, float]:
    """{option: share} of `BODY_SHARES`, `BodySettings`' default where the config has none."""
    return {n: float(ds.get(n, getattr(body_episodes.BodySettings, n))) for n in BODY_SHARES}


def _body_sizes(cfg) -> tuple[tuple[str, tuple[float, float]], ...]:
    """`dataset.sizes`: {family: [low, high]} (m), the defaults where a family has none."""
    given = cfg["dataset"].get("sizes") or {}
    sizes = dict(DEFAULT_SIZES)
    for name, r in given.items():
        if name not in BODY_FAMILIES:
            raise UserError(f"dataset.sizes.{name}: not a body family ({', '.join(BODY_FAMILIES)})")
        try:
            lo, hi = (float(x) for x in r)
        except (TypeError, ValueError):
            raise UserError(f"dataset.sizes.{name}={r}; give a range [low, high] in m") from None
        if not 0 < lo <= hi:
            raise UserError(f"dataset.sizes.{name}=[{lo}, {hi}]: need 0 < low <= high")
        sizes[name] = (lo, hi)
    return tuple(sizes.items())


def is_bodies(cfg) -> bool:
    """Whether the config's families are bodies (arms.bodies) rather than arms."""
    return any(f in BODY_FAMILIES for f in cfg["dataset"]["families"])


def body_settings(cfg) -> body_episodes.BodySettings:
    ds = cfg["dataset"]
    return body_episodes.BodySettings(
        T=int(cfg["T"]),
        fps=float(cfg["fps"]),
        sizes=_body_sizes(cfg),
        proportions=float(ds.get("proportions", 0.1)),
        **_body_shares(ds),
        min_joint_range=float(cfg["min_joint_range"]),
        motion_scale=float(cfg.get("motion_scale", 1.0)),
        start_yaw=None if cfg.get("start_yaw") is None else float(cfg["start_yaw"]),
        permute=bool(cfg["permute"]),
        camera=camera_ranges(cfg),
    )


def _substructures(family: str) -> tuple[str, ...]:
    if family in BODY_FAMILIES:
        return BODY_FAMILIES[family].substructures
    return get_family(family).end_effectors


def _generate(tasks: list[Task], st, batch: int = 100) -> list[Episode]:
    """Episodes of arms (`Settings`) or of bodies (`BodySettings`)."""
    if isinstance(st, body_episodes.BodySettings):
        return body_episodes.generate(tasks, st)
    return generate(tasks, st, batch=batch)


def camera_ranges(cfg) -> tuple[tuple[float, float], ...] | None:
    """The camera's (low, high) ranges in `VIEW_FIELDS` order, or None when it is off."""
    cam = cfg.get("camera") or {}
    enabled = cam.get("enabled", False)
    if not isinstance(enabled, bool):
        raise UserError(f"camera.enabled={enabled}; use true or false")
    if not enabled:
        return None
    ranges = []
    for name in VIEW_FIELDS:
        r = cam.get(name, [0, 360] if name == "azimuth" else [0, 0])
        try:
            lo, hi = (float(x) for x in r)
        except (TypeError, ValueError):
            raise UserError(f"camera.{name}={r}; give a range [low, high]") from None
        if hi < lo:
            raise UserError(f"camera.{name}=[{lo}, {hi}]: high is below low")
        ranges.append((lo, hi))
    tilt, _, persp, _ = ranges
    if tilt[0] < 0 or tilt[1] >= 90:
        raise UserError(f"camera.tilt={list(tilt)}: tilts must lie in [0, 90) degrees")
    if persp[0] < 0 or persp[1] >= 1:
        raise UserError(
            f"camera.perspective={list(persp)}: it must lie in [0, 1); 0 = orthographic"
        )
    return tuple(ranges)


def parse_shard(text) -> tuple[int, int]:
    try:
        i, n = (int(x) for x in str(text).split("/"))
    except ValueError:
        raise UserError(f"shard='{text}'; write it as I/N, e.g. shard=0/4") from None
    if not (n >= 1 and 0 <= i < n):
        raise UserError(f"shard={text}: need 0 <= I < N")
    return i, n


def output_path(cfg) -> Path:
    if cfg.get("out"):
        return Path(str(cfg["out"]))
    return Path(str(cfg["paths"]["data_dir"])) / f"{cfg['dataset']['name']}.h5"


def check_output(path: Path, overwrite: bool) -> None:
    if path.is_dir():
        raise UserError(f"out={path} is a directory; give a file name ending in .h5")
    if path.exists() and not overwrite:
        raise UserError(f"{path} exists; pass overwrite=true to replace it")
    try:  # root may write where os.access says yes and the kernel says no: try it
        path.parent.mkdir(parents=True, exist_ok=True)
        with tempfile.NamedTemporaryFile(dir=path.parent, prefix=f".{path.name}.", suffix=".probe"):
            pass
    except OSError as err:
        raise UserError(f"cannot write {path}: {err.strerror or err}") from None


def _joint_motion(cfg) -> tuple[float, float | None, float]:
    """(min_joint_range, max_joint_range or None, motion_scale); files made before the last two
    keys have neither (no upper limit, scale 1)."""
    high = cfg.get("max_joint_range")
    return (
        float(cfg["min_joint_range"]),
        None if high is None else float(high),
        float(cfg.get("motion_scale", 1.0)),
    )


def _base_motion(cfg) -> tuple[float, float]:
    """(amplitude, yaw) of a free base; files made before the option have neither key."""
    bm = cfg.get("base_motion") or {}
    return float(bm.get("amplitude", 0.3)), float(bm.get("yaw", 0.5))


def settings(cfg) -> Settings | body_episodes.BodySettings:
    ds = cfg["dataset"]
    register_extra_families(cfg)
    if is_bodies(cfg):
        return body_settings(cfg)
    dyn = ds["kinematics"] == "dynamic"
    free = bool(cfg.get("free_base", False))
    nv, nz, ns = pad_sizes(list(ds["families"]), dyn)
    nv += len(BASE_JOINTS) if free else 0
    NO = int(ds["n_objects"])
    amp, yaw = _base_motion(cfg)
    return Settings(
        T=int(cfg["T"]),
        fps=float(cfg["fps"]),
        dynamic=dyn,
        length_min=float(cfg["link_length"]["min"]),
        length_max=float(cfg["link_length"]["max"]),
        dimensions_seed=_dimensions_seed(cfg),
        slide_amplitude=tuple(float(x) for x in cfg["slide_amplitude"]),
        slide_law=str(cfg.get("slide_law", "sine")),
        slide_cycles=_slide_cycles(cfg),
        drive=str(cfg.get("drive", "track")),
        min_joint_range=_joint_motion(cfg)[0],
        max_joint_range=_joint_motion(cfg)[1],
        motion_scale=_joint_motion(cfg)[2],
        max_ik_error=float(cfg["max_ik_error"]),
        permute=bool(cfg["permute"]),
        spatial=is_spatial(cfg),
        free_base=free,
        base_amplitude=amp,
        base_yaw=yaw,
        start_yaw=None if cfg.get("start_yaw") is None else float(cfg["start_yaw"]),
        camera=camera_ranges(cfg),
        pad_dofs=NO * nv,
        pad_free=nz,
        pad_sites=NO * ns,
    )


def _slide_cycles(cfg) -> tuple[float, float]:
    """`slide_cycles` [low, high]: periods per episode of a sliding link (law sine)."""
    c = cfg.get("slide_cycles", SLIDE_CYCLES)
    try:
        lo, hi = (float(x) for x in c)
    except (TypeError, ValueError):
        lo = hi = float("nan")
    if not 0 < lo <= hi:
        raise UserError(f"slide_cycles={c}; use [low, high] periods per episode, 0 < low <= high")
    return lo, hi


def _dimensions_seed(cfg) -> int | None:
    """`dimensions`: 'episode' (each episode draws its sizes) or 'substructure' (one draw per
    family and sub-structure, from the dataset seed)."""
    return int(cfg["seed"]) if str(cfg.get("dimensions", "episode")) == "substructure" else None


def is_spatial(cfg) -> bool:
    """Whether the config's families are spatial (3-D) arms."""
    return any(f in BODY_FAMILIES or get_family(f).spatial for f in cfg["dataset"]["families"])


def pad_sizes(families: list[str], dynamic: bool) -> tuple[int, int, int]:
    """Most dofs, free hinges and sites of one arm over `families` (fixed by the config)."""
    nv = nz = ns = 1
    rng = np.random.default_rng(0)
    for f in families:
        fam = get_family(f)
        for ee in fam.end_effectors:
            bp = blueprint(fam, ee, draw_dimensions(fam, rng, 0.2, 0.4))
            slides = sum(1 for b in bp.bodies if b.slide) if dynamic else 0
            nv = max(nv, len(bp.hinges) + slides)
            nz = max(nz, len(bp.free_hinges))
            ns = max(ns, sum(len(b.sites) for b in bp.bodies))
    return nv, nz, ns


# --------------------------------------------------------------------------------------------
# plan and splits


def _tag(name: str) -> int:
    return zlib.crc32(name.encode())


def groups(cfg) -> tuple[list[str], list[str]]:
    """(train families, test families) of the 'unseen' split: the families named in
    `unseen_test_families` and those of `unseen_test_links` links test."""
    test_links = set(int(x) for x in cfg["dataset"].get("unseen_test_links") or [])
    named = set(cfg["dataset"].get("unseen_test_families") or [])
    fams = list(cfg["dataset"]["families"])
    test = [
        f
        for f in fams
        if f in named or (f not in BODY_FAMILIES and get_family(f).n_links in test_links)
    ]
    return [f for f in fams if f not in test], test


def plan(cfg) -> list[Task]:
    """All episodes of a config, in file order: scene arms and per-episode seed."""
    register_extra_families(cfg)
    ds = cfg["dataset"]
    seed, E, NO = int(cfg["seed"]), int(cfg["episodes_per_structure"]), int(ds["n_objects"])
    rng = np.random.default_rng([seed, _tag(ds["name"]), 0])
    train_f, test_f = groups(cfg)
    scenes = []
    for f in ds["families"]:
        ees = _substructures(f)
        group = test_f if f in test_f else train_f
        for m in range(E):
            arms = [(f, ees[m % len(ees)])]
            for _ in range(NO - 1):  # the other arms: same group, so 'unseen' stays unseen
                g = group[int(rng.integers(len(group)))]
                gees = get_family(g).end_effectors
                arms.append((g, gees[int(rng.integers(len(gees)))]))
            scenes.append(tuple(arms))
    order = rng.permutation(len(scenes))
    ss = np.random.SeedSequence([seed, _tag(ds["name"]), 1])
    seeds = (ss.generate_state(len(scenes), dtype=np.uint64) >> np.uint64(1)).astype(np.int64)
    return [Task(i, scenes[j], int(seeds[i])) for i, j in enumerate(order)]


def plan_sizes(tasks: list[Task]) -> tuple[int, int]:
    """K_max and E_max of a plan (the padding of every file made from it)."""
    k = e = 0
    rng = np.random.default_rng(0)
    cache: dict[tuple[str, str], tuple[int, int]] = {}
    for t in tasks:
        kk = ee = 0
        for arm in t.arms:
            if arm not in cache and arm[0] in BODY_FAMILIES:  # a tree: links = keypoints - 1
                n = BODY_FAMILIES[arm[0]].n_keypoints(arm[1])
                cache[arm] = (n, n - 1)
            if arm not in cache:
                fam = get_family(arm[0])
                bp = blueprint(fam, arm[1], draw_dimensions(fam, rng, 0.2, 0.4))
                cache[arm] = (len(bp.keypoints), len(bp.edges))
            kk += cache[arm][0]
            ee += cache[arm][1]
        k, e = max(k, kk), max(e, ee)
    return k, e


def make_splits(cfg, structures: np.ndarray) -> dict[str, dict[str, np.ndarray]]:
    """'seen' (per family: test, val, train) and 'unseen' (test on the test-group families)."""
    ds = cfg["dataset"]
    rng = np.random.default_rng([int(cfg["seed"]), _tag(ds["name"]), 2])
    n_test = int(ds.get("seen_test_per_structure", 15))
    val_frac = float(ds.get("val_fraction", 0.1))
    fams = list(ds["families"])

    def carve(idx: np.ndarray, n_out: int) -> tuple[np.ndarray, np.ndarray]:
        idx = rng.permutation(idx)
        return idx[:n_out], idx[n_out:]

    def n_val(n: int) -> int:
        return min(n - 1, max(1, round(val_frac * n))) if n >= 2 else 0

    seen = {"train": [], "val": [], "test": []}
    for f in fams:
        idx = np.flatnonzero(structures == f)
        k = min(n_test, max(1, round(len(idx) * 0.12))) if len(idx) >= 3 else 0
        test, rest = carve(idx, k)
        val, train = carve(rest, n_val(len(rest)))
        seen["test"].append(test)
        seen["val"].append(val)
        seen["train"].append(train)
    splits = {"seen": {p: np.sort(np.concatenate(v)).astype(np.int64) for p, v in seen.items()}}
    train_f, test_f = groups(cfg)
    if test_f and train_f:
        un = {"train": [], "val": [], "test": []}
        for f in fams:
            idx = np.flatnonzero(structures == f)
            if f in test_f:
                un["test"].append(idx)
            else:
                val, train = carve(idx, n_val(len(idx)))
                un["val"].append(val)
                un["train"].append(train)
        splits["unseen"] = {p: np.sort(np.concatenate(v)).astype(np.int64) for p, v in un.items()}
    return splits


def check_unseen(arrays: dict, splits: dict) -> None:
    """No test graph of 'unseen' may be isomorphic to a training graph (raises otherwise)."""
    if "unseen" not in splits:
        return
    pair = find_isomorphic_pair(
        arrays["adjacency"],
        arrays["n_keypoints"],
        splits["unseen"]["train"],
        splits["unseen"]["test"],
    )
    if pair is not None:
        raise RuntimeError(f"unseen split broken: test episode {pair[1]} ~ train episode {pair[0]}")


# --------------------------------------------------------------------------------------------
# arrays


def pack(episodes: list[Episode], K: int, E: int, T: int) -> dict[str, np.ndarray]:
    """Padded schema arrays of a list of episodes."""
    n = len(episodes)
    D = episodes[0].keypoints.shape[-1] if episodes else 2  # 2, or 3: spatial, no camera
    a = {
        "keypoints": np.full((n, T, K, D), np.nan, dtype=np.float32),
        "adjacency": np.zeros((n, K, K), dtype=np.uint8),
        "n_keypoints": np.zeros(n, dtype=np.int16),
        "object_id": np.full((n, K), -1, dtype=np.int16),
        "structure": np.array([e.structure for e in episodes], dtype=object),
        "substructure": np.array([e.substructure for e in episodes], dtype=object),
        "n_links": np.array([e.n_links for e in episodes], dtype=np.int16),
        "links": np.full((n, E, 2), -1, dtype=np.int16),
        "link_type": np.full((n, E), -1, dtype=np.int8),
        "link_length": np.full((n, T, E), np.nan, dtype=np.float32),
        "seed": np.array([e.seed for e in episodes], dtype=np.int64),
        "ik_error": np.array([e.ik_error for e in episodes], dtype=np.float32),
        "loop_residual": np.array([e.loop_residual for e in episodes], dtype=np.float32),
        "joint_range_min": np.array([e.joint_range_min for e in episodes], dtype=np.float32),
    }
    if episodes and episodes[0].camera is not None:  # a config has a camera for all or none
        dw = episodes[0].keypoints_world.shape[-1]
        a["keypoints_world"] = np.full((n, T, K, dw), np.nan, dtype=np.float32)
        a["camera_view"] = np.array([e.camera.as_array() for e in episodes], dtype=np.float64)
        a["camera_centre"] = np.array([e.camera_centre for e in episodes], dtype=np.float64)
        a["camera_extent"] = np.array([e.camera_extent for e in episodes], dtype=np.float64)
    for i, e in enumerate(episodes):
        k, m = e.keypoints.shape[1], len(e.links)
        a["keypoints"][i, :, :k] = e.keypoints
        if e.camera is not None:
            a["keypoints_world"][i, :, :k] = e.keypoints_world
        a["adjacency"][i, :k, :k] = e.adjacency
        a["n_keypoints"][i] = k
        a["object_id"][i, :k] = e.object_id
        a["links"][i, :m] = e.links
        a["link_type"][i, :m] = e.link_type
        a["link_length"][i, :, :m] = e.link_length
    return a


def _concat(parts: list[dict[str, np.ndarray]]) -> dict[str, np.ndarray]:
    return {k: np.concatenate([p[k] for p in parts], axis=0) for k in parts[0]}


def versions() -> dict[str, str]:
    import h5py
    import mujoco

    try:
        pkg = importlib.metadata.version("structure-learning")
    except importlib.metadata.PackageNotFoundError:
        pkg = "unknown"
    return {
        "arms": pkg,
        "mujoco": mujoco.__version__,
        "numpy": np.__version__,
        "h5py": h5py.__version__,
    }


def file_attrs(cfg) -> dict[str, str]:
    ds = cfg["dataset"]
    fams = {}
    for f in ds["families"]:
        if f in BODY_FAMILIES:  # links = keypoints - 1; a tree's counts are its largest
            body = BODY_FAMILIES[f]
            keypoints = {s: body.n_keypoints(s) for s in body.substructures}
            fams[f] = {"n_links": max(keypoints.values()) - 1, "keypoints": keypoints}
            continue
        fam = get_family(f)
        fams[f] = {
            "n_links": fam.n_links,
            "keypoints": {e: fam.n_keypoints(e) for e in fam.end_effectors},
        }
    attrs = {
        "config": yaml.safe_dump(content_config(cfg), sort_keys=True),
        "versions": yaml.safe_dump(versions(), sort_keys=True),
        "families": yaml.safe_dump(fams, sort_keys=True),
        "setting": str(ds["name"]),
        "link_types": yaml.safe_dump(list(BODY_LINK_TYPES if is_bodies(cfg) else LINK_TYPES)),
        "fps": float(cfg["fps"]),
        # coordinates per keypoint in `keypoints`: a camera's image has 2
        "dim": 3 if is_spatial(cfg) and camera_ranges(cfg) is None else 2,
        "motion": "spatial" if is_spatial(cfg) else "planar",
    }
    if camera_ranges(cfg) is not None:
        attrs["camera_view_fields"] = yaml.safe_dump(list(VIEW_FIELDS))
    return attrs


# --------------------------------------------------------------------------------------------
# generation


@dataclass
class _Job:
    settings: Settings
    tasks: list[Task]
    K: int
    E: int
    families: dict  # extra families to register in the worker
    batch: int = 100


def _run_job(job: _Job) -> dict[str, np.ndarray]:
    for name, fam in job.families.items():
        REGISTRY.setdefault(name, fam)
    episodes = _generate(job.tasks, job.settings, batch=job.batch)
    return pack(episodes, job.K, job.E, job.settings.T)


def _save_npz(path: Path, arrays: dict[str, np.ndarray]) -> None:
    tmp = path.with_name(path.name + ".tmp")
    with open(tmp, "wb") as f:
        np.savez(f, **{k: (v.astype(str) if v.dtype == object else v) for k, v in arrays.items()})
    os.replace(tmp, path)


def _load_npz(path: Path) -> dict[str, np.ndarray]:
    with np.load(path) as z:
        return {k: (z[k].astype(object) if z[k].dtype.kind == "U" else z[k]) for k in z.files}


def _parts_dir(cfg, out: Path, lo: int, hi: int, size: int) -> Path:
    """The folder where finished chunks wait (resumable), tied to this exact content and
    range: a folder of another config or range is emptied; stale temp files are removed."""
    key = hashlib.sha256(
        (yaml.safe_dump(content_config(cfg), sort_keys=True) + f"{lo}:{hi}:{size}").encode()
    ).hexdigest()[:16]
    out.parent.mkdir(parents=True, exist_ok=True)
    parts_dir = out.with_name(f".{out.name}.parts")
    key_file = parts_dir / "key"
    if parts_dir.exists() and (not key_file.exists() or key_file.read_text() != key):
        shutil.rmtree(parts_dir, ignore_errors=True)  # another config or range: start afresh
    parts_dir.mkdir(exist_ok=True)
    (parts_dir / "key").write_text(key)
    for stale in out.parent.glob(f".{out.name}.*.tmp"):  # left by a writer that was killed
        stale.unlink(missing_ok=True)
    return parts_dir


def _run_chunks(cfg, jobs: list, todo: list[int], parts_dir: Path, total: int, quiet: bool):
    """Run the chunks not done yet (`jobs`, starting at `todo`), in worker processes, each
    saved to `parts_dir` as it finishes; a progress bar over the `total` episodes."""
    workers = int(cfg.get("workers", 0)) or os.cpu_count() or 1
    workers = min(workers, max(1, len(jobs)))
    show = bool(cfg.get("progress", True)) and not quiet
    from tqdm import tqdm

    bar = tqdm(
        total=total,
        initial=total - sum(len(j.tasks) for j in jobs),
        desc=f"arms {cfg['dataset']['name']}",
        unit="ep",
        disable=not show,
        file=sys.stderr,
    )
    if workers == 1:
        results = map(_run_job, jobs)
        pool = None
    else:
        pool = mp.get_context("fork").Pool(workers)
        results = pool.imap(_run_job, jobs)
    try:
        for s, arrays in zip(todo, results):
            _save_npz(parts_dir / f"c{s:08d}.npz", arrays)
            bar.update(len(arrays["seed"]))
    finally:
        if pool is not None:
            pool.terminate()
            pool.join()
        bar.close()


def generate_dataset(cfg, *, quiet: bool = False) -> Path:
    """Generate the file of `cfg` (a composed generator config); returns its path.

    Plans every episode, runs the chunks of this shard's range (resumable: `_parts_dir`,
    `_run_chunks`), then writes the file with its splits (or a shard's range)."""
    validate(cfg)
    out = output_path(cfg)
    check_output(out, bool(cfg.get("overwrite", False)))
    st = settings(cfg)
    tasks = plan(cfg)
    K, E = plan_sizes(tasks)
    N = len(tasks)
    shard = parse_shard(cfg["shard"]) if cfg.get("shard") is not None else None
    lo, hi = (0, N) if shard is None else (shard[0] * N // shard[1], (shard[0] + 1) * N // shard[1])
    size = int(cfg.get("chunk_size", 100))
    starts = list(range(lo, hi, size))
    parts_dir = _parts_dir(cfg, out, lo, hi, size)

    todo = [s for s in starts if not (parts_dir / f"c{s:08d}.npz").exists()]
    extra = {n: REGISTRY[n] for n in (cfg["dataset"].get("extra_families") or {})}
    batch = int(cfg.get("batch", 100))
    jobs = [_Job(st, tasks[s : min(s + size, hi)], K, E, extra, batch) for s in todo]
    _run_chunks(cfg, jobs, todo, parts_dir, hi - lo, quiet)

    arrays = _concat([_load_npz(parts_dir / f"c{s:08d}.npz") for s in starts])
    attrs = file_attrs(cfg)
    if shard is None:
        splits = make_splits(cfg, arrays["structure"])
        check_unseen(arrays, splits)
    else:
        splits = {}
        attrs.update(shard=f"{shard[0]}/{shard[1]}", episode_start=lo, episodes_total=N)
    write_episodes(out, Episodes(arrays=arrays, splits=splits, attrs=attrs), overwrite=True)
    shutil.rmtree(parts_dir, ignore_errors=True)
    return out


def merge(shards: list[str], out: str, overwrite: bool = False) -> Path:
    """Combine shard files into one file equal to a single run of the same config."""
    outp = Path(out)
    check_output(outp, overwrite)
    parts = []
    for s in shards:
        try:
            ep = read_episodes(s)
        except (FileNotFoundError, ValueError) as err:
            raise UserError(str(err)) from None
        if "shard" not in ep.attrs:
            raise UserError(f"{s} is not a shard (it has no 'shard' attribute)")
        parts.append(ep)
    configs = {str(p.attrs["config"]) for p in parts}
    if len(configs) != 1:
        raise UserError("the shards were made from different configs; they cannot be merged")
    parts.sort(key=lambda p: int(p.attrs["episode_start"]))
    total = int(parts[0].attrs["episodes_total"])
    pos = 0
    for p in parts:
        if int(p.attrs["episode_start"]) != pos:
            raise UserError(
                f"shards do not cover episodes {pos}.. contiguously (missing or repeated)"
            )
        pos += len(p)
    if pos != total:
        raise UserError(f"the shards hold {pos} of {total} episodes; some shard is missing")
    cfg = yaml.safe_load(next(iter(configs)))
    register_extra_families(cfg)
    arrays = _concat([p.arrays for p in parts])
    splits = make_splits(cfg, arrays["structure"])
    check_unseen(arrays, splits)
    attrs = {
        k: v
        for k, v in parts[0].attrs.items()
        if k not in ("shard", "episode_start", "episodes_total", "schema_version")
    }
    return write_episodes(outp, Episodes(arrays=arrays, splits=splits, attrs=attrs), overwrite=True)


def _padded(a: np.ndarray, shape: tuple[int, ...]) -> np.ndarray:
    """a padded at the end of every axis to `shape`, with the schema's padding value (NaN for
    floats, -1 for signed integers, 0 otherwise)."""
    if a.shape == shape:
        return a
    if a.dtype.kind == "f":
        fill = np.nan
    elif a.dtype.kind == "i":
        fill = -1
    else:
        fill = 0 if a.dtype != object else ""
    out = np.full(shape, fill, dtype=a.dtype)
    out[tuple(slice(0, n) for n in a.shape)] = a
    return out


def combine(files: list[str], out: str, overwrite: bool = False, lift: bool = False) -> Path:
    """Several dataset files (e.g. fixed and dynamic link lengths) as one, for training on all
    of them: episodes one file after the other, keypoints and links padded to the largest K and
    E, each split (those every file has) the union of the files' parts. Arrays that not every
    file has are left out. The files must agree on T and on the dimension D, or with `lift`
    planar (2-D) files join spatial (3-D) ones as the plane z = 0 of x-y-z keypoints."""
    outp = Path(out)
    check_output(outp, overwrite)
    if len(files) < 2:
        raise UserError("combine takes at least two files")
    parts = []
    for f in files:
        try:
            parts.append(read_episodes(f))
        except (FileNotFoundError, ValueError) as err:
            raise UserError(str(err)) from None
    shapes = {p["keypoints"].shape[1] for p in parts}
    dims = {int(p.attrs["dim"]) for p in parts}
    if lift and dims == {2, 3}:
        parts = [_lifted(p) if int(p.attrs["dim"]) == 2 else p for p in parts]
        dims = {3}
    if len(shapes) > 1 or len(dims) > 1:
        raise UserError(
            f"the files differ in frames T ({sorted(shapes)}) or dimension D ({sorted(dims)}); "
            "only files of one T and D combine (lift=true: 2-D files as z = 0 of 3-D ones)"
        )
    names = [k for k in parts[0].arrays if all(k in p.arrays for p in parts)]
    arrays = {}
    for k in names:
        ndim = parts[0][k].ndim
        if any(p[k].ndim != ndim for p in parts):
            continue
        shape = tuple(max(p[k].shape[a] for p in parts) for a in range(1, ndim))
        arrays[k] = np.concatenate([_padded(p[k], (len(p),) + shape) for p in parts], axis=0)
    offsets = np.cumsum([0] + [len(p) for p in parts[:-1]])
    common = set.intersection(*(set(p.splits) for p in parts))
    splits = {
        name: {
            part: np.concatenate(
                [
                    np.asarray(p.splits[name][part], dtype=np.int64) + o
                    for p, o in zip(parts, offsets)
                ]
            )
            for part in SPLIT_PARTS
        }
        for name in sorted(common)
    }
    attrs = {k: v for k, v in parts[0].attrs.items() if k not in ("schema_version", "config")}
    attrs["config"] = yaml.safe_dump(
        {
            "combined_from": [str(Path(f).name) for f in files],
            "configs": [yaml.safe_load(str(p.attrs["config"])) for p in parts],
        },
        sort_keys=True,
    )
    return write_episodes(outp, Episodes(arrays=arrays, splits=splits, attrs=attrs), overwrite=True)


def _lifted(ep: Episodes) -> Episodes:
    """A planar file's episodes as x-y-z keypoints on the plane z = 0 (NaN stays NaN)."""
    kp = np.asarray(ep["keypoints"])
    z = np.where(np.isnan(kp[..., :1]), np.nan, 0.0).astype(kp.dtype)
    arrays = {**ep.arrays, "keypoints": np.concatenate([kp, z], axis=-1)}
    arrays.pop("keypoints_world", None)  # a camera file's world keypoints would differ in D
    return Episodes(arrays=arrays, splits=ep.splits, attrs={**ep.attrs, "dim": 3})


def regenerate(path: str | os.PathLike, index: int) -> Episode:
    """Episode `index` of a file, made again alone from its stored seed and the file's config."""
    ep = read_episodes(path)
    cfg = yaml.safe_load(str(ep.attrs["config"]))
    register_extra_families(cfg)
    arms = parse_substructure(str(ep["structure"][index]), str(ep["substructure"][index]))
    task = Task(index, arms, int(ep["seed"][index]))
    assert scene_names(arms) == (ep["structure"][index], ep["substructure"][index])
    return _generate([task], settings(cfg))[0]
