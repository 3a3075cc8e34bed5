"""Data options for robustness: corrupt the episodes of a file once, or augment training batches.

`corrupt` (config key of train.py) changes the keypoints of the listed parts (train, val, test)
once, when the data are loaded; every model then sees the corrupted scenes, and the robustness
evaluation scores trained checkpoints on a corrupted test part. `augment` draws new noise and
missing keypoints for every training batch of the models that read raw keypoints (relational).

Scales are relative to the scene (structure_learning/transforms.py): noise sigma is a fraction of
the episode's mean link length (in the scene, before any camera), rates are per (frame,
keypoint) or per frame. Each episode's corruption depends only on the corruption seed and the
episode's index in the file, so the same config gives the same data whichever parts are
corrupted.

Keypoints are [.., 2] (planar x-y or a camera's image) or [.., 3] (spatial arms, x-y-z): noise,
missing keypoints and link lengths work in D dims, `similarity` turns a 3-D scene by a random
3-D rotation. `camera` (both options; off by default) views every listed episode through a
camera drawn for it (`arms.camera.sample_view`: tilt, azimuth, perspective, roll uniform in
their ranges; centre and extent of the scene from `arms.camera.scene_frame`) and gives its image,
[.., 2]: a planar scene is the plane z = 0, a spatial one is projected in 3-D. The view comes
from a random stream of its own (`[seed, episode, 0xCA]`), so the noise and missing keypoints
drawn with it are those drawn without it. Once a camera is on, the result is 2-D for the whole
file: the episodes of a 3-D file outside `parts` keep their x-y (the frontal view, uncentred),
as a planar file's keep theirs. With a uniform azimuth, a roll uniform in [0, 360] is the same
as a random turn of the scene in its plane before the camera. Missing positions stay NaN for the
models that read raw keypoints and are interpolated in time for the feature-based models, as
`structure-learning predict` does with a user's file.
"""

from __future__ import annotations

import dataclasses
from dataclasses import asdict, dataclass, field

import numpy as np
import torch

from arms.camera import CameraView, axes, project, sample_view, scene_frame
from structure_learning import transforms

PARTS = ("train", "val", "test")


#: the view fields a camera option draws, each a [low, high] range (degrees where angular)
CAMERA_RANGES = ("tilt", "azimuth", "perspective", "roll")


@dataclass(frozen=True)
class CameraRange:
    """A camera drawn per episode: each view field uniform in its [low, high] range."""

    enabled: bool = False
    tilt: tuple[float, float] = (0.0, 0.0)  # degrees between image plane and plane of motion
    azimuth: tuple[float, float] = (0.0, 360.0)  # degrees, the in-plane axis of the tilt
    perspective: tuple[float, float] = (0.0, 0.0)  # extent / camera distance; 0 orthographic
    roll: tuple[float, float] = (0.0, 360.0)  # degrees, turn of the image about its centre

    def __post_init__(self) -> None:
        limits = {"tilt": (0.0, 90.0), "perspective": (0.0, 1.0)}
        for name in CAMERA_RANGES:
            value = getattr(self, name)
            try:
                lo, hi = (float(v) for v in value)
            except (TypeError, ValueError):
                raise ValueError(f"camera.{name} must be [low, high], got {value}") from None
            if not lo <= hi:
                raise ValueError(f"camera.{name} must be [low, high] with low <= high, got {value}")
            a, b = limits.get(name, (-np.inf, np.inf))
            if not (a <= lo and hi < b):
                raise ValueError(f"camera.{name} must lie in [{a:g}, {b:g}), got {value}")
            object.__setattr__(self, name, (lo, hi))

    def draw(self, rng: np.random.Generator) -> CameraView:
        return sample_view(rng, self.tilt, self.azimuth, self.perspective, self.roll)

    def describe(self) -> str:
        parts = []
        for name in CAMERA_RANGES:
            lo, hi = getattr(self, name)
            parts.append(f"{name} {lo:g}" if lo == hi else f"{name} {lo:g}-{hi:g}")
        return "camera " + " ".join(parts)


def camera_range(cfg) -> CameraRange:
    if cfg is None or isinstance(cfg, CameraRange):
        return cfg or CameraRange()
    values = dict(cfg)
    for name in CAMERA_RANGES:
        if name in values and values[name] is not None and not isinstance(values[name], str):
            values[name] = tuple(values[name])
    try:
        return CameraRange(**values)
    except TypeError as err:  # an unknown key
        raise ValueError(f"camera: {err}") from None


@dataclass(frozen=True)
class Corruption:
    noise: float = 0.0  # Gaussian sigma, fraction of the episode's mean link length
    missing: float = 0.0  # probability that a keypoint is missing in a frame
    drop_frames: float = 0.0  # probability that a whole frame is missing (all keypoints)
    n_frames: int | None = None  # resample every episode of the file to this many frames
    similarity: bool = False  # random rotation, scale (0.5..2) and translation per episode
    camera: CameraRange = CameraRange()  # a camera's image [.., 2] of each episode (off)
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
            self.noise
            or self.missing
            or self.drop_frames
            or self.similarity
            or self.n_frames
            or self.camera.enabled
        )

    def describe(self) -> str:
        bits = [
            f"{k} {v}"
            for k, v in asdict(self).items()
            if k not in ("parts", "seed", "camera") and v not in (0, 0.0, None, False)
        ]
        if self.camera.enabled:
            bits.append(self.camera.describe())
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
    # per episode and batch, a fresh camera view (the keys of Corruption.camera): [.., 2] images
    camera: CameraRange = CameraRange()
    # this many extra copies of every training episode, each turned about its centre by a random
    # angle and mirrored with probability 1/2, made once at load time (so the feature models,
    # whose inputs are computed once, can use them too); not part of `active`
    copies: int = 0
    seed: int = field(default=0)

    def __post_init__(self) -> None:
        if not self.noise >= 0:
            raise ValueError(f"augment.noise must be >= 0, got {self.noise}")
        if isinstance(self.copies, bool) or int(self.copies) != self.copies or self.copies < 0:
            raise ValueError(f"augment.copies must be a whole number >= 0, got {self.copies}")
        if not 0 <= self.merge <= 1:
            raise ValueError(f"augment.merge must be in [0, 1], got {self.merge}")
        for name in ("missing", "remove"):
            if not 0 <= getattr(self, name) < 1:
                raise ValueError(f"augment.{name} must be in [0, 1), got {getattr(self, name)}")

    @property
    def active(self) -> bool:
        return bool(
            self.noise
            or self.missing
            or self.similarity
            or self.remove
            or self.merge
            or self.camera.enabled
        )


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
    prefix = "corrupt" if cls is Corruption else "augment"
    try:
        if "camera" in values:
            values["camera"] = camera_range(values["camera"])
        return cls(**values)
    except TypeError as err:  # an unknown key
        raise ValueError(f"{cls.__name__.lower()}: {err}") from None
    except ValueError as err:
        text = str(err)
        raise ValueError(text if text.startswith(prefix) else f"{prefix}.{text}") from None


def corruption(cfg=None, **extra) -> Corruption:
    """A Corruption from a config mapping (None: no corruption); one-line ValueError if bad."""
    return _from(Corruption, cfg, **extra)


def augment(cfg=None, **extra) -> Augment:
    return _from(Augment, cfg, **extra)


def episode_link_scale(keypoints: np.ndarray, links: np.ndarray) -> np.ndarray:
    """Mean link length of each episode: keypoints [N, T, K, D], links [N, E, 2] -> [N]."""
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
    """The keypoints [N, T, K, D] with `spec` applied to the episodes listed (indices into N;
    default all); NaN = missing. `n_frames` resamples every episode (T changes); a camera makes
    them [N, T, K, 2] (the unlisted episodes keep x-y)."""
    src = np.asarray(keypoints, dtype=np.float32)
    kp = np.array(src[..., :2] if spec.camera.enabled else src, dtype=np.float32, copy=True)
    n_keypoints = np.asarray(n_keypoints)
    episodes = np.arange(len(kp)) if episodes is None else np.asarray(episodes)
    scale = episode_link_scale(src[episodes], links[episodes]) if spec.noise else None
    for row, n in enumerate(episodes):
        rng = np.random.default_rng([spec.seed, int(n), 0xC0])
        k = int(n_keypoints[n])
        x = kp[n, :, :k]
        if spec.camera.enabled:  # its own stream: the other draws do not move
            view = spec.camera.draw(np.random.default_rng([spec.seed, int(n), 0xCA]))
            x = view_image(src[n, :, :k], view)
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


def view_image(points: np.ndarray, view: CameraView) -> np.ndarray:
    """The image [T, k, 2] (float32) of one scene's points [T, k, 2 or 3] seen by `view`, the
    camera looking at the centre of their bounding box over the clip (`scene_frame`)."""
    centre, extent = scene_frame(points)
    return project(points, view, centre, extent).astype(np.float32)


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
    """A training batch with fresh corruption: keypoints [B, K, T, D] (D = 2 or 3; NaN in
    padding), mask [B, K], link_scale [B] (mean link length of each episode) -> (keypoints,
    mask); keypoints are [B, K, T, 2] with a camera; the mask loses the keypoints `remove`
    takes out of the scene."""
    if spec.camera.enabled:  # first: noise and missing keypoints are the tracker's, in the image
        seed = int(torch.randint(0, 2**62, (1,), generator=generator))
        rng = np.random.default_rng(seed)
        views = [spec.camera.draw(rng) for _ in range(len(keypoints))]
        keypoints = view_batch(keypoints, mask, views)
    b, k, t, d = keypoints.shape
    x = keypoints.clone()
    if spec.similarity:
        rot = _rotations(b, d, generator)
        scale = torch.exp(torch.empty(b).uniform_(np.log(0.5), np.log(2.0), generator=generator))
        shift = torch.empty(b, 1, 1, d).uniform_(-1.0, 1.0, generator=generator)
        x = _turn(x, rot, scale) + shift.to(x.dtype)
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


def view_batch(keypoints: torch.Tensor, mask: torch.Tensor, views: list[CameraView]):
    """The images [B, K, T, 2] of scenes keypoints [B, K, T, D] (D = 2: the plane z = 0, or 3),
    scene b seen by views[b] looking at the centre of its bounding box (as `view_image`, batched
    in torch; NaN stays NaN)."""
    b, _, _, d = keypoints.shape
    p = keypoints.double()
    if d == 2:
        p = torch.cat([p, torch.zeros_like(p[..., :1])], -1)
    seen = (torch.isfinite(p).all(-1) & mask[:, :, None])[..., None]  # [B, K, T, 1]
    lo = torch.where(seen, p, torch.inf).amin((1, 2))  # [B, 3]
    hi = torch.where(seen, p, -torch.inf).amax((1, 2))
    centre = 0.5 * (lo + hi)
    extent = (hi - lo).amax(-1).clamp(min=1e-6)  # [B]
    rot = torch.as_tensor(np.stack([axes(v) for v in views]), dtype=torch.float64)  # [B, 3, 3]
    q = torch.einsum("bktj,bji->bkti", p - centre[:, None, None], rot)  # camera coordinates
    persp = torch.tensor([v.perspective for v in views], dtype=torch.float64)
    dist = extent / persp.clamp(min=1e-12)  # an orthographic camera: factor 1 below
    factor = torch.where(
        persp[:, None, None] > 0, dist[:, None, None] / (dist[:, None, None] - q[..., 2]), 1.0
    )
    return (q[..., :2] * factor[..., None]).to(keypoints.dtype)


def _rotations(b: int, d: int, generator: torch.Generator) -> torch.Tensor:
    """[B] angles (d = 2, one draw each, as before 3-D keypoints) or [B, 3, 3] uniform random
    rotations (d = 3: QR of a Gaussian matrix, signs fixed, det +1)."""
    if d == 2:
        return torch.rand(b, generator=generator) * 2 * torch.pi
    q, r = torch.linalg.qr(torch.randn(b, 3, 3, generator=generator))
    q = q * torch.sign(torch.diagonal(r, dim1=-2, dim2=-1))[:, None, :]
    flip = torch.where(torch.linalg.det(q) < 0, -1.0, 1.0)
    return torch.cat([q[..., :1] * flip[:, None, None], q[..., 1:]], -1)


def _turn(x: torch.Tensor, rot: torch.Tensor, scale: torch.Tensor | float = 1.0):
    """Positions x [B, K, T, D] of each scene b turned by rot[b] (D = 2: an angle [B]; D = 3:
    a rotation [B, 3, 3]) and scaled by scale[b]."""
    if rot.ndim == 1:
        c, s = torch.cos(rot), torch.sin(rot)
        rot = torch.stack([torch.stack([c, -s], -1), torch.stack([s, c], -1)], -2)  # [B, 2, 2]
    scale = torch.as_tensor(scale, dtype=rot.dtype)
    rot = rot * (scale[:, None, None] if scale.ndim else scale)
    return torch.einsum("bktj,bij->bkti", x, rot.to(x.dtype))


def merge_scenes(
    keypoints: torch.Tensor,
    mask: torch.Tensor,
    adjacency: torch.Tensor,
    rate: float,
    generator: torch.Generator,
) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """Scenes with a second object: keypoints [B, K, T, D] (NaN where missing), mask [B, K],
    adjacency [B, K, K] -> the same with 2K keypoints. With probability `rate` scene b gets the
    keypoints of scene b + 1 (mod B) beside it, turned by a random rotation about its centre
    and moved so that the balls holding the two scenes over the whole clip lie apart (a gap of
    0 to half their radii, in a random direction: in the plane for D = 2, in space for D = 3);
    no pair across the two is linked. The other scenes get K padded slots."""
    b, k = mask.shape
    d = keypoints.shape[-1]
    chosen = (torch.rand(b, generator=generator) < rate) & (b > 1)
    partner = torch.roll(torch.arange(b), -1)
    seen = torch.isfinite(keypoints).all(-1) & mask[:, :, None]  # [B, K, T]
    x = torch.where(seen[..., None], keypoints, torch.zeros_like(keypoints))
    count = seen.sum((1, 2)).clamp(min=1)[:, None]
    centre = x.sum((1, 2)) / count  # [B, D]
    reach = torch.where(seen, (x - centre[:, None, None]).norm(dim=-1), 0.0).amax((1, 2))
    rot = _rotations(b, d, generator)
    if d == 2:
        heading = torch.rand(b, generator=generator) * 2 * torch.pi
        direction = torch.stack([torch.cos(heading), torch.sin(heading)], -1)
    else:
        direction = torch.randn(b, d, generator=generator)
        direction = direction / direction.norm(dim=-1, keepdim=True).clamp(min=1e-12)
    gap = torch.rand(b, generator=generator) * 0.5
    other = _turn(keypoints[partner] - centre[partner][:, None, None], rot)
    apart = (reach + reach[partner]) * (1.0 + gap)
    place = centre + apart[:, None] * direction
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


def turned_copies(episodes, parts: dict[str, np.ndarray], copies: int, seed: int = 0):
    """(episodes, parts) with `copies` extra copies of every episode of parts['train'] appended
    to every array (arms.schema.Episodes) and to parts['train'].

    Copy c of episode n is turned about its centre (the mean of its valid keypoints over all
    frames) by an angle uniform in [0, 2 pi) in the plane of the first two coordinates, and
    mirrored (x -> -x about the centre, before the turn) with probability 1/2, from the stream
    [seed, n, c, 0x7A]: a turned or mirrored mechanism is a mechanism with the same links. The
    same object when copies is 0."""
    if copies <= 0:
        return episodes, parts
    arrays = episodes.arrays
    n_total = len(arrays["keypoints"])
    train = np.asarray(parts["train"], dtype=np.int64)
    src = np.repeat(train, copies)
    new = {name: np.asarray(a)[src] for name, a in arrays.items()}
    kp = np.array(new["keypoints"], dtype=np.float64, copy=True)  # [M, T, K, D]
    for row, n in enumerate(src):
        k = int(new["n_keypoints"][row])
        rng = np.random.default_rng([seed, int(n), row % copies, 0x7A])
        x = kp[row, :, :k, :2]
        centre = np.nanmean(x.reshape(-1, 2), axis=0)
        angle = rng.uniform(0, 2 * np.pi)
        c, s = np.cos(angle), np.sin(angle)
        rot = np.array([[c, -s], [s, c]])
        if rng.random() < 0.5:
            rot = rot @ np.diag([-1.0, 1.0])
        kp[row, :, :k, :2] = (x - centre) @ rot.T + centre
    new["keypoints"] = kp.astype(np.asarray(arrays["keypoints"]).dtype)
    out = {name: np.concatenate([np.asarray(a), new[name]]) for name, a in arrays.items()}
    parts = dict(parts)
    parts["train"] = np.concatenate([train, n_total + np.arange(len(src))])
    return dataclasses.replace(episodes, arrays=out), parts
