"""Per-keypoint input signals of the models (thesis 4.1): positions, jerk, Welch PSD.

    keypoint_features(keypoints [T, K, 2], config) -> {"xy", "jerk": [K, T', 2], "psd": [K, F, 2]}
    episode_features(keypoints [N, T, K, 2], n_keypoints [N], config) -> same with a leading N

`jerk` is `numpy.gradient` along time (central differences inside, one-sided at the ends; the
thesis' eq. 4.1-4.3), applied `jerk_order` times. `psd` is `scipy.signal.welch` of the x-y
positions along time. Every signal is min-max scaled to `range` (thesis eq. 3.1-3.2; [0, 1]
by default): per signal (each keypoint coordinate on its own, the dataclass default), per
episode (one range over all keypoints and both coordinates, which keeps the geometry between
keypoints), or per dataset (one fixed range of each signal, fitted on the training episodes
by `fit_ranges` and kept in `fitted_ranges`, which also keeps the metric scale: a link is as
long in a large arm as in a small one; the trainer's default). Padded keypoints (NaN in the
dataset) get zeros. Everything is vectorised over episodes and keypoints.

`cached_episode_features` computes a dataset's features once and keeps them in memory, and
optionally in a `.npz` file next to the dataset, keyed by a hash of the keypoints and the
feature config.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import logging
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy.signal import welch

log = logging.getLogger(__name__)

FEATURE_NAMES = ("xy", "jerk", "psd")
SCALINGS = ("dataset", "episode", "signal", "none")
CACHES = ("memory", "file", "none")


@dataclass(frozen=True)
class FeatureConfig:
    nperseg: int = 58  # Welch segment length; 58 gives 30 frequency bins
    noverlap: int | None = None  # None: half a segment
    fs: float = 1.0  # sampling rate (frames per unit time); scales the frequency axis only
    jerk_order: int = 1  # times numpy.gradient is applied (the thesis applies it once)
    log_psd: bool = False  # log10 of the PSD before scaling
    stride: int = 8  # keep every stride-th frame of xy and jerk (the PSD uses every frame)
    scaling: str = "dataset"  # signal | episode | dataset | none
    # (min, max) of the scaled signals (thesis eq. 3.2); (-1, 1) centres them on zero
    range: tuple[float, float] = (-1.0, 1.0)
    # scaling=dataset: {"xy", "jerk", "psd": [min, max]} fitted on the training episodes
    fitted_ranges: dict | None = None
    cache: str = "memory"  # memory | file | none

    def __post_init__(self):
        lo, hi = (float(v) for v in self.range)
        if not lo < hi:
            raise ValueError(f"features.range must be [min, max] with min < max, got {self.range}")
        object.__setattr__(self, "range", (lo, hi))
        if self.fitted_ranges is not None:
            try:
                ranges = {k: [float(v[0]), float(v[1])] for k, v in self.fitted_ranges.items()}
            except (AttributeError, TypeError, IndexError, ValueError):
                ranges = None
            if ranges is None or set(ranges) != set(FEATURE_NAMES):
                raise ValueError(
                    f"features.fitted_ranges must give [min, max] of each of {FEATURE_NAMES}"
                )
            object.__setattr__(self, "fitted_ranges", ranges)
        if self.scaling not in SCALINGS:
            raise ValueError(f"features.scaling must be one of {SCALINGS}, got '{self.scaling}'")
        if self.cache not in CACHES:
            raise ValueError(f"features.cache must be one of {CACHES}, got '{self.cache}'")
        if self.nperseg < 2:
            raise ValueError(f"features.nperseg must be at least 2, got {self.nperseg}")
        if self.stride < 1:
            raise ValueError(f"features.stride must be at least 1, got {self.stride}")
        if self.jerk_order < 1:
            raise ValueError(f"features.jerk_order must be at least 1, got {self.jerk_order}")

    @property
    def n_bins(self) -> int:
        return self.nperseg // 2 + 1

    def key(self) -> dict:
        """The settings that change the feature values (not where they are cached)."""
        d = dataclasses.asdict(self)
        d.pop("cache")
        # options at their first values: the key of files cached before them stays the same
        if d["range"] == (0.0, 1.0):
            d.pop("range")
        else:
            d["range"] = list(d["range"])
        if d["fitted_ranges"] is None:
            d.pop("fitted_ranges")
        return d


def feature_config(config: FeatureConfig | dict | None = None) -> FeatureConfig:
    if config is None:
        return FeatureConfig()
    if isinstance(config, FeatureConfig):
        return config
    fields = {f.name for f in dataclasses.fields(FeatureConfig)}
    unknown = sorted(set(config) - fields)
    if unknown:
        raise ValueError(f"unknown feature settings: {', '.join(unknown)}")
    return FeatureConfig(**dict(config))


def jerk(x: np.ndarray, order: int = 1, axis: int = 1) -> np.ndarray:
    """`numpy.gradient` of `x` along `axis` (time), applied `order` times."""
    for _ in range(order):
        x = np.gradient(x, axis=axis)
    return x


def welch_psd(x: np.ndarray, config: FeatureConfig, axis: int = 1) -> tuple[np.ndarray, np.ndarray]:
    """(frequencies [F], PSD with `axis` replaced by F) of `x` along `axis` (time)."""
    t = x.shape[axis]
    if config.nperseg > t:
        raise ValueError(
            f"features.nperseg={config.nperseg} is longer than the episodes ({t} frames); "
            f"set features.nperseg <= {t}"
        )
    freqs, psd = welch(x, fs=config.fs, nperseg=config.nperseg, noverlap=config.noverlap, axis=axis)
    return freqs, psd


def minmax_scale(
    x: np.ndarray, axes: tuple[int, ...], where: np.ndarray | None = None
) -> np.ndarray:
    """Scale `x` to [0, 1] over `axes`, using only entries where `where` is True (broadcast);
    a constant signal becomes 0."""
    where = np.ones_like(x, dtype=bool) if where is None else np.broadcast_to(where, x.shape)
    lo = np.min(x, axis=axes, keepdims=True, where=where, initial=np.inf)
    hi = np.max(x, axis=axes, keepdims=True, where=where, initial=-np.inf)
    span = hi - lo
    ok = np.isfinite(span) & (span > 0)
    return np.where(ok, (x - np.where(ok, lo, 0.0)) / np.where(ok, span, 1.0), 0.0)


def _raw_features(
    keypoints: np.ndarray, n_keypoints: np.ndarray | None, config: FeatureConfig
) -> tuple[dict[str, np.ndarray], np.ndarray]:
    """Unscaled float64 signals {"xy", "jerk": [N, K, T', D], "psd": [N, K, F, D]} (zero at
    padded keypoints) and the valid-keypoint mask [N, K] of keypoints [N, T, K, D]; D is 2
    (what the feature models read) or 3 (spatial files, whose DataModules still carry them)."""
    kp = np.asarray(keypoints, dtype=np.float64)
    if kp.ndim != 4 or kp.shape[-1] not in (2, 3):
        raise ValueError(f"keypoints must be [N, T, K, 2] or [N, T, K, 3]; got shape {kp.shape}")
    n, t, k, _ = kp.shape
    if n_keypoints is None:
        valid = ~np.isnan(kp).any(axis=(1, 3))  # [N, K]
    else:
        valid = np.arange(k)[None, :] < np.asarray(n_keypoints)[:, None]
    kp = np.where(valid[:, None, :, None], kp, 0.0)
    if np.isnan(kp).any():
        raise ValueError("keypoints contain NaN inside the valid keypoints")
    kp = kp.transpose(0, 2, 1, 3)  # [N, K, T, 2]
    raw = {"xy": kp, "jerk": jerk(kp, config.jerk_order, axis=2)}
    _, psd = welch_psd(kp, config, axis=2)
    if config.stride > 1:  # after the gradient and the PSD, which want every frame
        raw = {name: x[:, :, :: config.stride] for name, x in raw.items()}
    raw["psd"] = np.log10(psd + 1e-12) if config.log_psd else psd
    return raw, valid


def fit_ranges(keypoints: np.ndarray, n_keypoints: np.ndarray | None, config=None) -> dict:
    """The min-max ranges of `scaling: dataset`: {"xy", "jerk", "psd": [min, max]} of each
    signal over every valid keypoint, frame and coordinate of these (training) episodes."""
    config = feature_config(config)
    raw, valid = _raw_features(keypoints, n_keypoints, config)
    mask = valid[:, :, None, None]
    ranges = {}
    for name, x in raw.items():
        where = np.broadcast_to(mask, x.shape)
        lo = float(np.min(x, where=where, initial=np.inf))
        hi = float(np.max(x, where=where, initial=-np.inf))
        if not (np.isfinite(lo) and np.isfinite(hi)):
            raise ValueError("features.scaling=dataset: no valid keypoints to fit the ranges on")
        ranges[name] = [lo, hi]
    return ranges


def episode_features(
    keypoints: np.ndarray, n_keypoints: np.ndarray | None = None, config=None
) -> dict[str, np.ndarray]:
    """Features of N episodes at once.

    keypoints: [N, T, K, 2] (NaN in padding); n_keypoints: [N] valid keypoints (default: all
    keypoints without NaN). Returns float32 arrays {"xy", "jerk": [N, K, T', 2],
    "psd": [N, K, F, 2]} (T' = ceil(T / stride)), zero at padded keypoints.
    """
    config = feature_config(config)
    if config.scaling == "dataset" and config.fitted_ranges is None:
        raise ValueError(
            "features.scaling=dataset needs the ranges fitted on the training episodes "
            "(features.fitted_ranges, which training fills in and checkpoints carry)"
        )
    raw, valid = _raw_features(keypoints, n_keypoints, config)
    out = {}
    mask = valid[:, :, None, None]
    lo, hi = config.range
    for name, x in raw.items():
        if config.scaling == "signal":
            x = minmax_scale(x, axes=(2,))  # each keypoint coordinate over its sequence
        elif config.scaling == "episode":
            x = minmax_scale(x, axes=(1, 2, 3), where=mask)  # padding out of the range
        elif config.scaling == "dataset":  # one fixed map: other data may leave [lo, hi]
            x_min, x_max = config.fitted_ranges[name]
            x = (x - x_min) / (x_max - x_min) if x_max > x_min else np.zeros_like(x)
        if config.scaling != "none":
            x = x * (hi - lo) + lo
        out[name] = np.where(mask, x, 0.0).astype(np.float32)
    return out


def keypoint_features(keypoints: np.ndarray, config=None) -> dict[str, np.ndarray]:
    """Features of one user array: keypoints [T, K, 2] -> {"xy", "jerk": [K, T, 2],
    "psd": [K, F, 2]} (float32, scaled to [0, 1]). NaN keypoints count as padding."""
    kp = np.asarray(keypoints)
    if kp.ndim != 3 or kp.shape[-1] != 2:
        raise ValueError(f"keypoints must be [T, K, 2]; got shape {kp.shape}")
    return {k: v[0] for k, v in episode_features(kp[None], None, config).items()}


_MEMORY: dict[str, dict[str, np.ndarray]] = {}


def features_key(keypoints: np.ndarray, n_keypoints: np.ndarray, config: FeatureConfig) -> str:
    """Hash of the dataset content the features depend on and the feature config."""
    h = hashlib.blake2b(digest_size=8)
    h.update(np.ascontiguousarray(keypoints).tobytes())
    h.update(np.ascontiguousarray(n_keypoints).astype(np.int64).tobytes())
    h.update(json.dumps(config.key(), sort_keys=True).encode())
    return h.hexdigest()


def cached_episode_features(
    keypoints: np.ndarray,
    n_keypoints: np.ndarray,
    config=None,
    dataset_path: str | os.PathLike | None = None,
) -> dict[str, np.ndarray]:
    """`episode_features`, computed once per (content, config) and kept in memory; with
    `config.cache == "file"` also in `<dataset>.features-<key>.npz` next to the dataset."""
    config = feature_config(config)
    if config.cache == "none":
        return episode_features(keypoints, n_keypoints, config)
    key = features_key(keypoints, n_keypoints, config)
    if key in _MEMORY:
        return _MEMORY[key]
    cache_file = None
    if config.cache == "file" and dataset_path is not None:
        p = Path(dataset_path)
        cache_file = p.with_name(f"{p.name}.features-{key}.npz")
        if cache_file.is_file():
            try:
                with np.load(cache_file) as z:
                    feats = {name: z[name] for name in FEATURE_NAMES}
                _MEMORY[key] = feats
                return feats
            except (OSError, KeyError, ValueError):
                log.warning("ignoring unreadable feature cache %s", cache_file)
    feats = episode_features(keypoints, n_keypoints, config)
    _MEMORY[key] = feats
    if cache_file is not None:
        tmp = cache_file.with_name(f".{cache_file.name}.{os.getpid()}.tmp.npz")
        try:
            np.savez(tmp, **feats)
            os.replace(tmp, cache_file)
        except OSError as err:  # a read-only data folder: keep the memory cache only
            log.warning("could not write feature cache %s (%s)", cache_file, err)
            Path(tmp).unlink(missing_ok=True)
    return feats


def clear_memory_cache() -> None:
    _MEMORY.clear()
