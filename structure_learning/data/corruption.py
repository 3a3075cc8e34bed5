"""Data options for robustness: corrupt the episodes of a file once (numpy; fresh corruption of
every training batch is `structure_learning.data.augment`, in torch).

`corrupt` (config key of train.py) changes the keypoints of the listed parts (train, val, test)
once, when the data are loaded; every model then sees the corrupted scenes, and the robustness
evaluation scores trained checkpoints on a corrupted test part. `augment` draws new noise and
missing keypoints for every training batch of the models that read raw keypoints (relational).

Scales are relative to the scene (structure_learning/data/transforms.py): noise sigma is a fraction of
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
from dataclasses import asdict, dataclass

import numpy as np

from arms.camera import CameraView, project, sample_view, scene_frame
from structure_learning.data import transforms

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


def check_ranges(options, prefix: str, at_least_zero=(), fractions=(), rates=()) -> None:
    """A one-line ValueError for the first field of `options` out of its range: `at_least_zero`
    >= 0, `fractions` in [0, 1], `rates` in [0, 1) (shared by Corruption and augment.Augment)."""
    for names, ok, what in [
        (at_least_zero, lambda v: v >= 0, ">= 0"),
        (fractions, lambda v: 0 <= v <= 1, "in [0, 1]"),
        (rates, lambda v: 0 <= v < 1, "in [0, 1)"),
    ]:
        for name in names:
            value = getattr(options, name)
            if not ok(value):
                raise ValueError(f"{prefix}.{name} must be {what}, got {value}")


def any_set(options, names) -> bool:
    """Whether any of the fields `names` of `options` is set, or its camera is on."""
    return any(getattr(options, name) for name in names) or options.camera.enabled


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
        check_ranges(self, "corrupt", at_least_zero=("noise",), rates=("missing", "drop_frames"))
        if self.n_frames is not None and int(self.n_frames) < 16:
            raise ValueError(f"corrupt.n_frames must be >= 16, got {self.n_frames}")
        bad = [p for p in self.parts if p not in PARTS]
        if bad:
            raise ValueError(f"corrupt.parts: unknown part {bad[0]!r}; parts are {PARTS}")

    @property
    def active(self) -> bool:
        return any_set(self, ("noise", "missing", "drop_frames", "similarity", "n_frames"))

    def describe(self) -> str:
        bits = [
            f"{k} {v}"
            for k, v in asdict(self).items()
            if k not in ("parts", "seed", "camera") and v not in (0, 0.0, None, False)
        ]
        if self.camera.enabled:
            bits.append(self.camera.describe())
        return ", ".join(bits) + f" on {'/'.join(self.parts)}" if bits else "none"


def options_from(cls, cfg, **extra):
    """`cls` (Corruption or augment.Augment) from a config mapping; one-line ValueError if bad."""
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
    return options_from(Corruption, cfg, **extra)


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
            x = transforms.drop_frames(x, spec.drop_frames, rng)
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
    [seed, n, c, 0x7A]: a turned or mirrored mechanism is a mechanism with the same links. Only
    `keypoints` turn (`keypoints_world` of a camera file is copied as it is). The same object
    when copies is 0."""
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
        rot = transforms.random_rotation(rng, 2)
        if rng.random() < 0.5:
            rot = rot @ np.diag([-1.0, 1.0])
        kp[row, :, :k, :2] = (x - centre) @ rot.T + centre
    new["keypoints"] = kp.astype(np.asarray(arrays["keypoints"]).dtype)
    out = {name: np.concatenate([np.asarray(a), new[name]]) for name, a in arrays.items()}
    parts = dict(parts)
    parts["train"] = np.concatenate([train, n_total + np.arange(len(src))])
    return dataclasses.replace(episodes, arrays=out), parts
