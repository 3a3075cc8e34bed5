"""Data options for robustness: corrupt the episodes of a file once, or augment training batches.

`corrupt` (config key of train.py) changes the keypoints of the listed parts (train, val, test)
once, when the data are loaded; every model then sees the corrupted scenes, and the robustness
evaluation scores trained checkpoints on a corrupted test part. `augment` draws new noise and
missing keypoints for every training batch of the models that read raw keypoints (relational).

Scales are relative to the scene (structure_learning/transforms.py): noise sigma is a fraction of
the episode's mean link length, rates are per (frame, keypoint) or per frame. Each episode's
corruption depends only on the corruption seed and the episode's index in the file, so the same
config gives the same data whichever parts are corrupted. Missing positions stay NaN for the
models that read raw keypoints and are interpolated in time for the feature-based models, as
`structure-learning predict` does with a user's file.
"""

from __future__ import annotations

import dataclasses
from dataclasses import asdict, dataclass, field

import numpy as np
import torch

from structure_learning import transforms

PARTS = ("train", "val", "test")


@dataclass(frozen=True)
class Corruption:
    noise: float = 0.0  # Gaussian sigma, fraction of the episode's mean link length
    missing: float = 0.0  # probability that a keypoint is missing in a frame
    drop_frames: float = 0.0  # probability that a whole frame is missing (all keypoints)
    n_frames: int | None = None  # resample every episode of the file to this many frames
    similarity: bool = False  # random rotation, scale (0.5..2) and translation per episode
    parts: tuple[str, ...] = ("test",)
    seed: int = 0

    def __post_init__(self) -> None:
        if not self.noise >= 0:
            raise ValueError(f"corrupt.noise must be >= 0, got {self.noise}")
        for name in ("missing", "drop_frames"):
            if not 0 <= getattr(self, name) < 1:
                raise ValueError(f"corrupt.{name} must be in [0, 1), got {getattr(self, name)}")
        if self.n_frames is not None and int(self.n_frames) < 16:
            raise ValueError(f"corrupt.n_frames must be >= 16, got {self.n_frames}")
        bad = [p for p in self.parts if p not in PARTS]
        if bad:
            raise ValueError(f"corrupt.parts: unknown part {bad[0]!r}; parts are {PARTS}")

    @property
    def active(self) -> bool:
        return bool(
            self.noise or self.missing or self.drop_frames or self.similarity or self.n_frames
        )

    def describe(self) -> str:
        bits = [
            f"{k} {v}"
            for k, v in asdict(self).items()
            if k not in ("parts", "seed") and v not in (0, 0.0, None, False)
        ]
        return ", ".join(bits) + f" on {'/'.join(self.parts)}" if bits else "none"


@dataclass(frozen=True)
class Augment:
    noise: float = 0.0  # per episode, sigma uniform in [0, noise] x its mean link length
    missing: float = 0.0  # per episode, missing rate uniform in [0, missing]
    similarity: bool = False  # random rotation, scale and translation per episode
    # per episode, each keypoint removed from the scene with this probability (its pairs leave
    # the loss; at least 3 keypoints stay): the same structure seen in varied company
    remove: float = 0.0
    # per episode, the probability that the next scene of the batch is set down beside it
    # (turned at random, discs apart): several objects in one scene, none linked to another
    merge: float = 0.0
    seed: int = field(default=0)

    def __post_init__(self) -> None:
        if not self.noise >= 0:
            raise ValueError(f"augment.noise must be >= 0, got {self.noise}")
        if not 0 <= self.merge <= 1:
            raise ValueError(f"augment.merge must be in [0, 1], got {self.merge}")
        for name in ("missing", "remove"):
            if not 0 <= getattr(self, name) < 1:
                raise ValueError(f"augment.{name} must be in [0, 1), got {getattr(self, name)}")

    @property
    def active(self) -> bool:
        return bool(self.noise or self.missing or self.similarity or self.remove or self.merge)


def _from(cls, cfg, **extra):
    if cfg is None:
        return cls(**extra)
    if isinstance(cfg, cls):
        return cfg
    values = {**dict(cfg), **extra}
    if "parts" in values:
        values["parts"] = tuple(values["parts"])
    if values.get("n_frames") is not None:
        values["n_frames"] = int(values["n_frames"])
    try:
        return cls(**values)
    except TypeError as err:  # an unknown key
        raise ValueError(f"{cls.__name__.lower()}: {err}") from None


def corruption(cfg=None, **extra) -> Corruption:
    """A Corruption from a config mapping (None: no corruption); one-line ValueError if bad."""
    return _from(Corruption, cfg, **extra)


def augment(cfg=None, **extra) -> Augment:
    return _from(Augment, cfg, **extra)


def episode_link_scale(keypoints: np.ndarray, links: np.ndarray) -> np.ndarray:
    """Mean link length of each episode: keypoints [N, T, K, 2], links [N, E, 2] -> [N]."""
    out = np.ones(len(keypoints))
    for n in range(len(keypoints)):
        ok = links[n][(links[n] >= 0).all(1)]
        if len(ok):
            out[n] = transforms.mean_link_length(keypoints[n], ok)
    return out


def corrupt_keypoints(
    keypoints: np.ndarray,
    n_keypoints: np.ndarray,
    links: np.ndarray,
    spec: Corruption,
    episodes: np.ndarray | None = None,
) -> np.ndarray:
    """The keypoints [N, T, K, 2] with `spec` applied to the episodes listed (indices into N;
    default all); NaN = missing. `n_frames` resamples every episode (T changes)."""
    kp = np.array(keypoints, dtype=np.float32, copy=True)
    n_keypoints = np.asarray(n_keypoints)
    episodes = np.arange(len(kp)) if episodes is None else np.asarray(episodes)
    scale = episode_link_scale(kp[episodes], links[episodes]) if spec.noise else None
    for row, n in enumerate(episodes):
        rng = np.random.default_rng([spec.seed, int(n), 0xC0])
        k = int(n_keypoints[n])
        x = kp[n, :, :k]
        if spec.similarity:
            x = transforms.random_similarity(x, rng)
        if spec.noise:
            x = transforms.add_noise(x, spec.noise, float(scale[row]), rng)
        if spec.missing:
            x = transforms.drop_keypoints(x, spec.missing, rng)
        if spec.drop_frames:
            t = x.shape[0]
            lost = rng.random(t) < spec.drop_frames
            if (~lost).sum() < min(16, t):
                lost[rng.choice(t, size=min(16, t), replace=False)] = False
            x = x.copy()
            x[lost] = np.nan
        kp[n, :, :k] = x
    if spec.n_frames:
        kp = transforms.resample_frames(kp, int(spec.n_frames))  # time is axis -3
    return np.ascontiguousarray(kp)


def fill_missing(keypoints: np.ndarray, n_keypoints: np.ndarray) -> np.ndarray:
    """NaN inside the valid keypoints filled by linear interpolation over time (nearest value
    at the ends), for the models that need complete input; padding stays NaN."""
    kp = np.array(keypoints, copy=True)
    for n in range(len(kp)):
        k = int(n_keypoints[n])
        holes = np.isnan(kp[n, :, :k]).any(-1)  # [T, k]
        if holes.all(0).any():
            i = int(np.flatnonzero(holes.all(0))[0])
            raise ValueError(f"episode {n}: keypoint {i} is missing in every frame")
        transforms.interpolate_gaps(kp[n, :, :k], holes)  # a view: fills kp in place
    return kp


def augment_batch(
    keypoints: torch.Tensor,
    mask: torch.Tensor,
    link_scale: torch.Tensor,
    spec: Augment,
    generator: torch.Generator,
) -> tuple[torch.Tensor, torch.Tensor]:
    """A training batch with fresh corruption: keypoints [B, K, T, 2] (NaN in padding), mask
    [B, K], link_scale [B] (mean link length of each episode) -> (keypoints, mask); the mask
    loses the keypoints `remove` takes out of the scene."""
    b, k, t, _ = keypoints.shape
    x = keypoints.clone()
    if spec.similarity:
        angle = torch.rand(b, generator=generator) * 2 * torch.pi
        scale = torch.exp(torch.empty(b).uniform_(np.log(0.5), np.log(2.0), generator=generator))
        shift = torch.empty(b, 1, 1, 2).uniform_(-1.0, 1.0, generator=generator)
        x = _turn(x, angle, scale) + shift.to(x.dtype)
        link_scale = link_scale * scale
    if spec.noise:
        sigma = torch.rand(b, generator=generator) * spec.noise * link_scale
        x = x + torch.randn(x.shape, generator=generator) * sigma[:, None, None, None]
    if spec.missing:
        rate = torch.rand(b, generator=generator) * spec.missing
        lost = torch.rand((b, k, t), generator=generator) < rate[:, None, None]
        lost[..., :2] = False  # every keypoint keeps its first two frames
        x = torch.where(lost[..., None] & mask[:, :, None, None], torch.nan, x)
    x = torch.where(mask[:, :, None, None], x, keypoints)
    if spec.remove:
        gone = (torch.rand((b, k), generator=generator) < spec.remove) & mask
        kept = mask & ~gone
        short = kept.sum(1) < torch.minimum(mask.sum(1), torch.tensor(3))
        gone[short] = False  # too few left: the episode stays whole
        mask = mask & ~gone
        x = torch.where(mask[:, :, None, None], x, torch.nan)
    return x, mask


def _turn(x: torch.Tensor, angle: torch.Tensor, scale: torch.Tensor | float = 1.0):
    """Positions x [B, K, T, 2] of each scene b turned by angle[b] and scaled by scale[b]."""
    c, s = torch.cos(angle) * scale, torch.sin(angle) * scale
    rot = torch.stack([torch.stack([c, -s], -1), torch.stack([s, c], -1)], -2)  # [B, 2, 2]
    return torch.einsum("bktj,bij->bkti", x, rot.to(x.dtype))


def merge_scenes(
    keypoints: torch.Tensor,
    mask: torch.Tensor,
    adjacency: torch.Tensor,
    rate: float,
    generator: torch.Generator,
) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """Scenes with a second object: keypoints [B, K, T, 2] (NaN where missing), mask [B, K],
    adjacency [B, K, K] -> the same with 2K keypoints. With probability `rate` scene b gets the
    keypoints of scene b + 1 (mod B) beside it, turned by a random angle about its centre and
    moved so that the discs holding the two scenes over the whole clip lie apart (a gap of 0 to
    half their radii); no pair across the two is linked. The other scenes get K padded slots."""
    b, k = mask.shape
    chosen = (torch.rand(b, generator=generator) < rate) & (b > 1)
    partner = torch.roll(torch.arange(b), -1)
    seen = torch.isfinite(keypoints).all(-1) & mask[:, :, None]  # [B, K, T]
    x = torch.where(seen[..., None], keypoints, torch.zeros_like(keypoints))
    count = seen.sum((1, 2)).clamp(min=1)[:, None]
    centre = x.sum((1, 2)) / count  # [B, 2]
    reach = torch.where(seen, (x - centre[:, None, None]).norm(dim=-1), 0.0).amax((1, 2))
    angle = torch.rand(b, generator=generator) * 2 * torch.pi
    heading = torch.rand(b, generator=generator) * 2 * torch.pi
    gap = torch.rand(b, generator=generator) * 0.5
    other = _turn(keypoints[partner] - centre[partner][:, None, None], angle)
    apart = (reach + reach[partner]) * (1.0 + gap)
    place = centre + apart[:, None] * torch.stack([torch.cos(heading), torch.sin(heading)], -1)
    other = other + place.to(x.dtype)[:, None, None]
    joined = mask[partner] & chosen[:, None]
    other = torch.where(joined[:, :, None, None], other, torch.full_like(other, torch.nan))
    adj = adjacency.new_zeros(b, 2 * k, 2 * k)
    adj[:, :k, :k] = adjacency
    adj[:, k:, k:] = adjacency[partner] * joined[:, :, None] * joined[:, None, :]
    return torch.cat([keypoints, other], 1), torch.cat([mask, joined], 1), adj


def corrupt_episodes(episodes, parts: dict[str, np.ndarray], spec: Corruption):
    """A copy of `episodes` (arms.schema.Episodes) whose keypoints have `spec` applied to the
    episodes of `spec.parts`; the same object when `spec` is inactive."""
    if not spec.active:
        return episodes
    idx = [np.asarray(parts[p], dtype=np.int64) for p in spec.parts if p in parts]
    chosen = np.unique(np.concatenate(idx)) if idx else np.zeros(0, dtype=np.int64)
    arrays = dict(episodes.arrays)
    arrays["keypoints"] = corrupt_keypoints(
        arrays["keypoints"], arrays["n_keypoints"], arrays["links"], spec, chosen
    )
    return dataclasses.replace(episodes, arrays=arrays)
