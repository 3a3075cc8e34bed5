"""Readers for users' keypoint files: one entry point, `read_keypoints`, for every format.

Formats (`--format`, `auto` picks by extension and, for .csv and .h5, by content):

- `npz`: array `keypoints` [T, K, 2] or [T, K, 3], optional `names` [K] (str)
- `npy`: one array [T, K, 2] or [T, K, 3]
  (`auto` tells the two apart by their first bytes, a zip archive or `\x93NUMPY`; a file that is
  neither is refused, and arrays of Python objects are never loaded: no pickle is ever read)
- `csv`: long form, one row per frame and keypoint, header `frame,keypoint,x,y` (keypoint by
  name or by integer index; an optional `z` column for 3-D keypoints; an optional
  `individual` column for several tracked individuals; an empty x, y or z is a missing value)
- `h5`: HDF5 with dataset `keypoints` [T, K, 2] or [T, K, 3], optional `names`; a dataset
  file of `python -m arms` ([N, T, K_max, D]) with `--episode I`
- `dlc`: DeepLabCut predictions (.csv or .h5), single or multi-animal
- `sleap`: SLEAP analysis HDF5 (.h5: datasets `tracks` [tracks, 2, nodes, frames],
  `node_names`, `track_names`) or project (.slp)

`dlc` and `sleap` are read by `movement` (`pip install 'structure-learning[pose]'`), not by a
parser of our own. Every problem with a file is an `InputError` whose message is one line.
"""

from __future__ import annotations

import csv
import os
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

import numpy as np

FORMATS = ("auto", "npz", "npy", "csv", "h5", "dlc", "sleap")
_EXTENSIONS = {".npz": "npz", ".npy": "npy", ".slp": "sleap"}
_H5_EXTENSIONS = (".h5", ".hdf5", ".hdf")
_NPY_MAGIC = b"\x93NUMPY"
_ZIP_MAGICS = (b"PK\x03\x04", b"PK\x05\x06")  # a zip archive (an empty one: the second)
#: what a SLEAP analysis HDF5 file holds besides `tracks` (`movement` reads these)
SLEAP_DATASETS = ("tracks", "node_names", "track_names")
POSE_EXTRA_HINT = "install the optional extra: pip install 'structure-learning[pose]'"


class InputError(ValueError):
    """A keypoint file or array that cannot be used; the message is one line for people."""


@dataclass
class KeypointData:
    """Keypoints read from a file.

    keypoints: float64 [T, K, D] (D = 2, or 3 for x-y-z), NaN where a keypoint is missing.
    names: K keypoint names. object_id: [K] int, which individual / object a keypoint belongs
    to (None for a single one). individuals: the names behind object_id.
    """

    keypoints: np.ndarray
    names: list[str]
    source: str
    format: str
    object_id: np.ndarray | None = None
    individuals: list[str] | None = None


def read_keypoints(
    path: str | os.PathLike,
    format: str = "auto",
    individual: str | None = None,
    episode: int | None = None,
) -> KeypointData:
    """Read keypoints from `path`.

    format: one of FORMATS. individual: keep only this tracked individual (default: all of
    them together, as one multi-object scene). episode: which episode of a file holding
    several ([N, T, K, 2], e.g. a dataset file of `python -m arms`).
    """
    path = Path(path)
    if format not in FORMATS:
        raise InputError(f"unknown format '{format}' (use one of: {', '.join(FORMATS)})")
    if not path.exists():
        raise InputError(f"file not found: {path}")
    if path.is_dir():
        raise InputError(f"{path} is a folder, not a keypoint file")
    fmt = detect_format(path) if format == "auto" else format
    reader = {
        "npz": _read_npz,
        "npy": _read_npy,
        "csv": _read_csv,
        "h5": _read_h5,
        "dlc": _read_dlc,
        "sleap": _read_sleap,
    }[fmt]
    data = reader(path, episode)
    data.format = fmt
    if individual is not None:
        data = _select_individual(data, individual)
    return data


def detect_format(path: Path) -> str:
    """The format of `path` from its extension, looking inside .csv and .h5 files."""
    ext = path.suffix.lower()
    if ext in (".npz", ".npy"):
        return _numpy_kind(path)
    if ext in _EXTENSIONS:
        return _EXTENSIONS[ext]
    if ext == ".csv":
        try:
            with open(path, newline="") as f:
                first = f.readline()
        except (OSError, UnicodeDecodeError) as e:
            raise InputError(f"cannot read {path}: {_reason(e)}") from None
        return "dlc" if first.split(",")[0].strip().lower() == "scorer" else "csv"
    if ext in _H5_EXTENSIONS:
        return _detect_h5(path)
    known = ".npz, .npy, .csv, .h5, .hdf5, .slp"
    raise InputError(
        f"cannot tell the format of {path} from its extension '{ext or '(none)'}' "
        f"(known: {known}); pass --format ({', '.join(FORMATS[1:])})"
    )


def _detect_h5(path: Path) -> str:
    h5py = _h5py()
    try:
        with h5py.File(path, "r") as f:
            keys = set(f.keys())
            pandas_table = any("pandas_type" in f[k].attrs for k in keys)
    except (OSError, ValueError) as e:
        raise InputError(
            f"cannot read {path} as HDF5 (unreadable or truncated): {_reason(e)}"
        ) from None
    if "keypoints" in keys:
        return "h5"
    if "tracks" in keys:
        _check_sleap_h5(path)
        return "sleap"
    if pandas_table or "df_with_missing" in keys:
        return "dlc"
    raise InputError(
        f"{path} has no dataset 'keypoints' and is neither a SLEAP analysis file nor a "
        f"DeepLabCut table (it holds: {', '.join(sorted(keys)) or 'nothing'})"
    )


def _numpy_kind(path: Path) -> str:
    """'npz' or 'npy' by the file's first bytes (a zip archive, or the NPY magic); InputError
    for anything else, whatever its name says."""
    try:
        with open(path, "rb") as f:
            head = f.read(8)
    except OSError as e:
        raise InputError(f"cannot read {path}: {_reason(e)}") from None
    if head.startswith(_NPY_MAGIC):
        return "npy"
    if head[:4] in _ZIP_MAGICS:
        return "npz"
    what = "is empty" if not head else f"starts with {head!r}"
    raise InputError(
        f"{path} is not an NPZ/NPY archive: it {what}, where a NumPy .npz file is a zip archive "
        "and an .npy file starts with b'\\x93NUMPY'; write keypoints with numpy.savez or "
        "numpy.save, or pass --format for another format"
    )


def _refuse_objects(dtype, what: str) -> None:
    if np.dtype(dtype).hasobject:
        raise InputError(
            f"{what} is an array of Python objects (dtype object), which is never loaded (a "
            "pickle can run code); save numbers as a float array and names as strings"
        )


def _npy_header_dtype(f):
    """The dtype of the NPY array `f` is positioned at (its header only; nothing is loaded)."""
    version = np.lib.format.read_magic(f)
    read = {
        (1, 0): np.lib.format.read_array_header_1_0,
        (2, 0): np.lib.format.read_array_header_2_0,
    }.get(version)
    if read is None:  # a newer header version: numpy's own reader decides
        return None
    return read(f)[2]


def _check_sleap_h5(path: Path) -> None:
    """InputError naming what a file with a dataset `tracks` lacks to be SLEAP analysis HDF5."""
    h5py = _h5py()
    try:
        with h5py.File(path, "r") as f:
            keys = sorted(f.keys())
            missing = [k for k in SLEAP_DATASETS if k not in f]
            tracks = f["tracks"] if "tracks" in f else None
            shape = tracks.shape if isinstance(tracks, h5py.Dataset) else None
            n_nodes = f["node_names"].shape if "node_names" in f else None
    except (OSError, ValueError) as e:
        raise InputError(
            f"cannot read {path} as HDF5 (unreadable or truncated): {_reason(e)}"
        ) from None
    problem = None
    if missing:
        problem = f"it has no {' or '.join(repr(k) for k in missing)}"
    elif shape is None or len(shape) != 4 or shape[1] != 2:
        problem = f"its 'tracks' has shape {list(shape) if shape else None}"
    elif n_nodes is None or len(n_nodes) != 1 or n_nodes[0] != shape[2]:
        problem = f"its 'node_names' does not name the {shape[2]} nodes of 'tracks'"
    if problem:
        raise InputError(
            f"{path} is not a SLEAP analysis file: {problem} (it holds: {', '.join(keys)}); "
            "SLEAP's analysis export holds 'tracks' [tracks, 2, nodes, frames], 'node_names' "
            "and 'track_names'; keypoints of your own go in a dataset 'keypoints' [T, K, 2]"
        )


def _reason(e: BaseException) -> str:
    text = str(e).strip().splitlines()
    return text[0] if text else type(e).__name__


def _h5py():
    import h5py

    return h5py


def _as_float_array(a, what: str) -> np.ndarray:
    try:
        return np.asarray(a, dtype=np.float64)
    except (TypeError, ValueError):
        raise InputError(f"{what} is not numeric (dtype {np.asarray(a).dtype})") from None


def _pick_episode(kp: np.ndarray, episode: int | None, path: Path) -> np.ndarray:
    if kp.ndim == 4:
        if episode is None:
            raise InputError(
                f"{path} holds {kp.shape[0]} episodes ([N, T, K, D] = {list(kp.shape)}); "
                "pick one with --episode I"
            )
        if not -kp.shape[0] <= episode < kp.shape[0]:
            raise InputError(f"episode {episode} is out of range: {path} holds {kp.shape[0]}")
        return kp[episode]
    if episode is not None:
        raise InputError(f"--episode was given but {path} holds a single episode")
    return kp


def _names(names, k: int, path: Path) -> list[str]:
    if names is None:
        return [str(i) for i in range(k)]
    names = [n.decode() if isinstance(n, bytes) else str(n) for n in np.asarray(names).ravel()]
    if len(names) != k:
        raise InputError(f"{path}: 'names' has {len(names)} entries for {k} keypoints")
    return names


def _k_of(kp: np.ndarray) -> int:
    return kp.shape[1] if kp.ndim >= 2 else 0


def _read_npz(path: Path, episode: int | None) -> KeypointData:
    if _numpy_kind(path) != "npz":
        raise InputError(
            f"{path} is an NPY file (one array), not an NPZ archive: pass --format npy or auto"
        )
    try:
        with np.load(path, allow_pickle=False) as z:
            files = list(z.files)
            if "keypoints" not in files:
                held = ", ".join(files[:8]) + (
                    f" and {len(files) - 8} more" if len(files) > 8 else ""
                )
                raise InputError(f"{path} has no array 'keypoints' (it holds: {held or 'nothing'})")
            for key in ("keypoints", "names"):
                if key in files:
                    with z.zip.open(f"{key}.npy") as member:
                        _refuse_objects(_npy_header_dtype(member) or "f8", f"'{key}' in {path}")
            kp = _as_float_array(z["keypoints"], f"'keypoints' in {path}")
            names = z["names"] if "names" in files else None
    except InputError:
        raise
    except Exception as e:  # zip and pickle errors of truncated or foreign files
        raise InputError(
            f"cannot read {path} as NPZ (unreadable or truncated): {_reason(e)}"
        ) from None
    kp = _pick_episode(kp, episode, path)
    return KeypointData(kp, _names(names, _k_of(kp), path), str(path), "npz")


def _read_npy(path: Path, episode: int | None) -> KeypointData:
    if _numpy_kind(path) != "npy":
        raise InputError(f"{path} is an NPZ archive, not an NPY file: pass --format npz or auto")
    try:
        with open(path, "rb") as f:
            _refuse_objects(_npy_header_dtype(f) or "f8", f"the array in {path}")
        kp = np.load(path, allow_pickle=False)
    except InputError:
        raise
    except Exception as e:
        raise InputError(
            f"cannot read {path} as NPY (unreadable or truncated): {_reason(e)}"
        ) from None
    kp = _pick_episode(_as_float_array(kp, f"the array in {path}"), episode, path)
    return KeypointData(kp, _names(None, _k_of(kp), path), str(path), "npy")


def _read_h5(path: Path, episode: int | None) -> KeypointData:
    h5py = _h5py()
    try:
        with h5py.File(path, "r") as f:
            if "keypoints" not in f:
                raise InputError(
                    f"{path} has no dataset 'keypoints' (it holds: {', '.join(f.keys()) or 'nothing'})"
                )
            kp = _as_float_array(f["keypoints"][()], f"'keypoints' in {path}")
            names = f["names"][()] if "names" in f else None
            n_kp = f["n_keypoints"][()] if "n_keypoints" in f else None
            object_id = f["object_id"][()] if "object_id" in f else None
    except InputError:
        raise
    except Exception as e:
        raise InputError(
            f"cannot read {path} as HDF5 (unreadable or truncated): {_reason(e)}"
        ) from None
    if kp.ndim == 4 and episode is not None and n_kp is not None:
        # a dataset file of `python -m arms`: cut the episode's padding off
        kp = _pick_episode(kp, episode, path)
        k = int(n_kp[episode])
        kp = kp[:, :k]
        oid = np.asarray(object_id[episode, :k]) if object_id is not None else None
        if oid is not None and len(np.unique(oid)) < 2:
            oid = None
        return KeypointData(kp, _names(None, k, path), str(path), "h5", object_id=oid)
    kp = _pick_episode(kp, episode, path)
    return KeypointData(kp, _names(names, _k_of(kp), path), str(path), "h5")


def _read_csv(path: Path, episode: int | None) -> KeypointData:
    if episode is not None:
        raise InputError("--episode applies to files with several episodes, not to CSV")
    try:
        with open(path, newline="") as f:
            rows = list(csv.reader(f))
    except (OSError, UnicodeDecodeError, csv.Error) as e:
        raise InputError(f"cannot read {path} as CSV: {_reason(e)}") from None
    rows = [r for r in rows if any(c.strip() for c in r)]
    if not rows:
        raise InputError(f"{path} is empty")
    header = [c.strip().lower() for c in rows[0]]
    need = ["frame", "keypoint", "x", "y"]
    missing = [c for c in need if c not in header]
    if missing:
        raise InputError(
            f"{path}: the CSV header needs columns frame,keypoint,x,y "
            f"(missing: {', '.join(missing)}; found: {','.join(header)})"
        )
    col = {c: header.index(c) for c in need}
    ind_col = header.index("individual") if "individual" in header else None
    body = rows[1:]
    if not body:
        raise InputError(f"{path} has a header but no rows")
    width = len(header)
    axes = ("x", "y", "z") if "z" in header else ("x", "y")
    col.update({c: header.index(c) for c in axes})
    frames, kps, inds, xy = [], [], [], np.empty((len(body), len(axes)))
    for n, r in enumerate(body):
        line = n + 2
        if len(r) < width:
            raise InputError(f"{path} line {line}: {len(r)} fields, the header has {width}")
        try:
            frames.append(int(float(r[col["frame"]])))
        except ValueError:
            raise InputError(
                f"{path} line {line}: frame '{r[col['frame']]}' is not a number"
            ) from None
        kps.append(r[col["keypoint"]].strip())
        inds.append(r[ind_col].strip() if ind_col is not None else "")
        for a, c in enumerate(axes):
            v = r[col[c]].strip()
            try:
                xy[n, a] = float(v) if v else np.nan
            except ValueError:
                raise InputError(f"{path} line {line}: {c} '{v}' is not a number") from None
    frame_ids, t_index = np.unique(np.asarray(frames), return_inverse=True)
    kp_names = _ordered_keypoint_names(kps)
    k_lookup = {n: i for i, n in enumerate(kp_names)}
    k_index = np.asarray([k_lookup[k] for k in kps])
    ind_names = list(dict.fromkeys(inds))
    i_lookup = {n: i for i, n in enumerate(ind_names)}
    i_index = np.asarray([i_lookup[i] for i in inds])
    arr = np.full((len(frame_ids), len(ind_names), len(kp_names), len(axes)), np.nan)
    arr[t_index, i_index, k_index] = xy
    return _from_individuals(arr, kp_names, ind_names if ind_col is not None else None, path, "csv")


def _ordered_keypoint_names(kps: list[str]) -> list[str]:
    """Keypoints by index (numeric order) when every one is an integer, else by first use."""
    unique = list(dict.fromkeys(kps))
    try:
        return sorted(unique, key=lambda k: int(k))
    except ValueError:
        return unique


def _from_individuals(
    arr: np.ndarray, kp_names: list[str], ind_names: list[str] | None, path: Path, fmt: str
) -> KeypointData:
    """[T, I, K, D] with individual names -> KeypointData with all individuals side by side."""
    t, n_ind, k, dim = arr.shape
    if ind_names is None or n_ind == 1:
        ind = ind_names if ind_names and ind_names[0] else None
        return KeypointData(arr[:, 0], list(kp_names), str(path), fmt, individuals=ind)
    names = [f"{i}/{n}" for i in ind_names for n in kp_names]
    object_id = np.repeat(np.arange(n_ind), k)
    return KeypointData(
        arr.reshape(t, n_ind * k, dim), names, str(path), fmt, object_id, list(ind_names)
    )


def _select_individual(data: KeypointData, individual: str) -> KeypointData:
    if data.individuals is None:
        raise InputError(f"--individual {individual}: {data.source} holds no named individuals")
    if individual not in data.individuals:
        raise InputError(
            f"individual '{individual}' is not in {data.source} "
            f"(it holds: {', '.join(data.individuals)})"
        )
    if data.object_id is None:  # a single named individual
        return data
    i = data.individuals.index(individual)
    keep = data.object_id == i
    prefix = f"{individual}/"
    names = [n[len(prefix) :] for n, m in zip(data.names, keep) if m]
    return KeypointData(
        data.keypoints[:, keep], names, data.source, data.format, None, [individual]
    )


def _movement_load(path: Path, software: str):
    try:
        import movement.io as mio
    except ImportError:
        raise InputError(f"reading {software} files needs `movement`: {POSE_EXTRA_HINT}") from None
    # movement >= 0.15 has one loader for every source; older ones only load_poses.from_file
    load = getattr(mio, "load_dataset", None)
    if load is None:
        from movement.io import load_poses

        load = load_poses.from_file
    try:
        with _quiet_movement():
            return load(path, source_software=software)
    except Exception as e:
        raise InputError(f"cannot read {path} as {software} output: {_reason(e)}") from None


@contextmanager
def _quiet_movement():
    """movement logs its errors to stderr (through loguru) before raising them; we report the
    error ourselves, in one line."""
    try:
        from loguru import logger
    except ImportError:
        yield
        return
    logger.disable("movement")
    try:
        yield
    finally:
        logger.enable("movement")


def _from_movement(ds, path: Path, fmt: str) -> KeypointData:
    pos = ds["position"].transpose("time", "individuals", "keypoints", "space")
    arr = np.asarray(pos.values, dtype=np.float64)[..., :2]
    kp_names = [str(n) for n in ds.coords["keypoints"].values]
    ind_names = [str(n) for n in ds.coords["individuals"].values]
    return _from_individuals(arr, kp_names, ind_names, path, fmt)


def _read_dlc(path: Path, episode: int | None) -> KeypointData:
    if episode is not None:
        raise InputError("--episode applies to files with several episodes, not to DeepLabCut")
    return _from_movement(_movement_load(path, "DeepLabCut"), path, "dlc")


def _read_sleap(path: Path, episode: int | None) -> KeypointData:
    if episode is not None:
        raise InputError("--episode applies to files with several episodes, not to SLEAP")
    if path.suffix.lower() != ".slp":  # an analysis HDF5 file: what movement reads must be there
        _check_sleap_h5(path)
    return _from_movement(_movement_load(path, "SLEAP"), path, "sleap")
