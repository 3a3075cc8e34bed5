"""The HDF5 dataset format shared by the generator (writer) and the learning code (reader).

One file per setting. N episodes, T frames, K_max keypoints, E_max links:

    keypoints     float32 [N, T, K_max, D]  D = attrs['dim']: x, y (planar world or camera
                                            image), x, y, z (spatial world); NaN in padding
    adjacency     uint8   [N, K_max, K_max] symmetric, zero diagonal, zero padding
    n_keypoints   int16   [N]
    object_id     int16   [N, K_max]        -1 in padding
    structure     str     [N]               family name
    substructure  str     [N]               variant name
    n_links       int16   [N]               links of the (largest) arm
    links         int16   [N, E_max, 2]     keypoint index pairs; -1 in padding
    link_length   float32 [N, T, E_max]     NaN in padding
    seed          int64   [N]               per-episode seed
    splits/<split>/<train|val|test>  int64 [*]  episode indices
    attrs: schema_version, config (YAML), versions (YAML), dim (2 or 3), motion
           ('planar' or 'spatial')

With a camera (docs/dataset.md), `keypoints` are its image coordinates (D = 2) and beside them:

    keypoints_world  float32 [N, T, K_max, Dw]  the scene's coordinates (Dw = 2 planar, 3 spatial)
    camera_view      float64 [N, 4]             tilt, azimuth, perspective, roll (arms.camera)
    camera_centre    float64 [N, 3]             the point the camera looks at (image origin)
    camera_extent    float64 [N]                the scene's size (distance = extent / perspective)

The generator also writes (extra arrays, read like the others; see docs/dataset.md):

    link_type        int8    [N, E_max]     codes into attrs['link_types']; -1 in padding
    ik_error         float32 [N]            largest tip tracking error (m)
    loop_residual    float32 [N]            largest loop-closure gap (m)
    joint_range_min  float32 [N]            smallest hinge range of motion (rad)

`structure_learning` reads files only through this module.
"""

from __future__ import annotations

import os
import tempfile
from dataclasses import dataclass, field
from pathlib import Path

import h5py
import numpy as np

SCHEMA_VERSION = 2
#: versions this code reads; version 1 (before cameras and spatial arms) is version 2 with
#: planar world keypoints, dim 2
READABLE_VERSIONS = (1, 2)

#: name -> (dtype, number of dimensions); extra datasets in a file are allowed.
ARRAYS: dict[str, tuple[str, int]] = {
    "keypoints": ("float32", 4),
    "adjacency": ("uint8", 3),
    "n_keypoints": ("int16", 1),
    "object_id": ("int16", 2),
    "structure": ("str", 1),
    "substructure": ("str", 1),
    "n_links": ("int16", 1),
    "links": ("int16", 3),
    "link_length": ("float32", 3),
    "seed": ("int64", 1),
}
SPLIT_PARTS = ("train", "val", "test")


class SchemaError(ValueError):
    """A file that is not a dataset of this schema; the message is one line for people."""


@dataclass
class Episodes:
    """Episodes held in memory, as the arrays of the schema (see the module docstring)."""

    arrays: dict[str, np.ndarray]
    splits: dict[str, dict[str, np.ndarray]] = field(default_factory=dict)
    attrs: dict[str, object] = field(default_factory=dict)

    def __len__(self) -> int:
        return int(self.arrays["keypoints"].shape[0])

    def __getitem__(self, name: str) -> np.ndarray:
        return self.arrays[name]

    def split(self, name: str, part: str) -> np.ndarray:
        """Episode indices of `part` (train, val, test) of split `name`."""
        if name not in self.splits:
            known = ", ".join(sorted(self.splits)) or "none"
            raise SchemaError(f"split '{name}' does not exist in this dataset (it has: {known})")
        if part not in self.splits[name]:
            raise SchemaError(f"split '{name}' has no part '{part}'")
        return self.splits[name][part]


def _check_arrays(arrays: dict[str, np.ndarray]) -> None:
    missing = [k for k in ARRAYS if k not in arrays]
    if missing:
        raise SchemaError(f"dataset is missing arrays: {', '.join(missing)}")
    n = arrays["keypoints"].shape[0]
    for name, (_, ndim) in ARRAYS.items():
        a = arrays[name]
        if a.ndim != ndim or a.shape[0] != n:
            raise SchemaError(
                f"array '{name}' has shape {a.shape}; expected {ndim} dimensions, {n} episodes"
            )


def write_episodes(
    path: str | os.PathLike,
    episodes: Episodes,
    *,
    overwrite: bool = False,
) -> Path:
    """Write `episodes` to `path` atomically: a temporary file in the same folder, then rename.

    A killed writer leaves no file at `path` (at most a `.tmp` file that the next run removes).
    """
    path = Path(path)
    _check_arrays(episodes.arrays)
    if path.exists() and not overwrite:
        raise FileExistsError(f"{path} exists; pass overwrite=true to replace it")
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    os.close(fd)
    try:
        with h5py.File(tmp, "w") as f:
            for name, (dtype, _) in ARRAYS.items():
                a = episodes.arrays[name]
                if dtype == "str":
                    f.create_dataset(
                        name, data=np.asarray(a, dtype=object), dtype=h5py.string_dtype()
                    )
                else:
                    f.create_dataset(name, data=np.asarray(a, dtype=dtype))
            for name, a in episodes.arrays.items():  # extra arrays, kept as they are
                if name not in ARRAYS:
                    f.create_dataset(name, data=a)
            for split, parts in episodes.splits.items():
                for part in SPLIT_PARTS:
                    f.create_dataset(
                        f"splits/{split}/{part}",
                        data=np.asarray(parts.get(part, []), dtype="int64"),
                    )
            f.attrs["schema_version"] = SCHEMA_VERSION
            for key, value in episodes.attrs.items():
                if key != "schema_version":
                    f.attrs[key] = value
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)  # mkstemp makes 0600; a dataset is for everyone to read
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path


def read_episodes(path: str | os.PathLike) -> Episodes:
    """Read a whole dataset file into memory; raises SchemaError with a one-line reason."""
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"dataset file {path} does not exist")
    try:
        f = h5py.File(path, "r")
    except OSError as err:
        raise SchemaError(f"{path} is not a readable HDF5 file ({err})") from None
    with f:
        version = f.attrs.get("schema_version")
        if version is None:
            raise SchemaError(f"{path} has no schema_version; it is not an arms dataset")
        if int(version) not in READABLE_VERSIONS:
            raise SchemaError(
                f"{path} has schema_version {int(version)}; this code reads versions "
                f"{', '.join(map(str, READABLE_VERSIONS))}: regenerate it with `make dataset`"
            )
        arrays: dict[str, np.ndarray] = {}
        for name in f:
            if name == "splits":
                continue
            a = f[name][()]
            if ARRAYS.get(name, ("",))[0] == "str":
                a = np.array([s.decode() if isinstance(s, bytes) else s for s in a], dtype=object)
            arrays[name] = a
        splits = {
            s: {p: f[f"splits/{s}/{p}"][()] for p in f[f"splits/{s}"]} for s in f.get("splits", {})
        }
        attrs = dict(f.attrs)
    attrs.setdefault("dim", 2)  # version 1 files: planar, world x-y
    attrs.setdefault("motion", "planar")
    _check_arrays(arrays)
    if arrays["keypoints"].shape[-1] != int(attrs["dim"]):
        raise SchemaError(
            f"{path}: keypoints have {arrays['keypoints'].shape[-1]} coordinates but attrs "
            f"dim={int(attrs['dim'])}; regenerate it with `python -m arms`"
        )
    return Episodes(arrays=arrays, splits=splits, attrs=attrs)


def _read_h5(path: Path) -> h5py.File:
    """`path` opened for reading; SchemaError (one line) for a missing or unreadable file."""
    if not path.is_file():
        raise SchemaError(f"{path} does not exist")
    try:
        return h5py.File(path, "r")
    except OSError as err:
        raise SchemaError(f"{path} is not a readable HDF5 file ({err})") from None


def _decoded(a: np.ndarray) -> np.ndarray:
    """Strings of an HDF5 dataset as Python str (object array); other arrays as they are."""
    if isinstance(a, np.ndarray) and a.dtype.kind in "OS":
        return np.array([s.decode() if isinstance(s, bytes) else s for s in a], dtype=object)
    return a


def schema_version(path: str | os.PathLike) -> int | None:
    """The file's `schema_version` attribute; None for an HDF5 file without one (a file people
    wrote themselves, e.g. only `keypoints` and `adjacency`)."""
    with _read_h5(Path(path)) as f:
        version = f.attrs.get("schema_version")
    return None if version is None else int(version)


def read_arrays(path: str | os.PathLike) -> Episodes:
    """Every dataset, split and attribute of an HDF5 file as it is, without the schema's checks
    (strings decoded): for files people write themselves, which may hold only `keypoints` and
    `adjacency` (and `splits/<name>/<part>`). SchemaError (one line) for an unreadable file."""
    path = Path(path)
    with _read_h5(path) as f:
        arrays, splits = {}, {}
        for name, item in f.items():
            if name == "splits" and isinstance(item, h5py.Group):
                for s, parts in item.items():
                    if not isinstance(parts, h5py.Group):
                        raise SchemaError(f"{path}: splits/{s} is not a group of train, val, test")
                    splits[s] = {p: parts[p][()] for p in parts}
            elif isinstance(item, h5py.Dataset):
                arrays[name] = _decoded(item[()])
        attrs = dict(f.attrs)
    return Episodes(arrays=arrays, splits=splits, attrs=attrs)


def read_episode(path: str | os.PathLike, index: int) -> Episodes:
    """Episode `index` of a dataset file, read alone: every top-level dataset's row `index`
    (a leading axis of 1 kept), the file's attrs, no splits. SchemaError (one line) for an
    unreadable file, one without `keypoints` or an index out of range."""
    path = Path(path)
    with _read_h5(path) as f:
        if "keypoints" not in f:
            raise SchemaError(f"{path} has no dataset 'keypoints'; it is not an arms dataset")
        n = f["keypoints"].shape[0]
        if not 0 <= index < n:
            raise SchemaError(f"episode {index} is out of range; {path.name} has {n} episodes")
        arrays = {
            name: _decoded(item[index : index + 1])
            for name, item in f.items()
            if isinstance(item, h5py.Dataset) and item.ndim >= 1 and item.shape[0] == n
        }
        attrs = dict(f.attrs)
    attrs.setdefault("dim", arrays["keypoints"].shape[-1])
    return Episodes(arrays=arrays, attrs=attrs)
