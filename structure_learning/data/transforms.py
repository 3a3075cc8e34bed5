"""Corruptions and symmetries of keypoint scenes, for augmentation and robustness evaluation.

Every function takes keypoints [..., T, K, D] (D = 2: x-y, or 3: x-y-z; NaN = missing or
padding), the number of valid keypoints where it matters, and a numpy Generator, and returns a
new array; inputs are never modified. Scales are relative to the scene, so one setting means the same on any dataset:

    add_noise(kp, sigma, link_scale, rng)   Gaussian noise, sigma as a fraction of link_scale
    drop_keypoints(kp, rate, rng)           each (frame, keypoint) missing with prob. `rate`
    drop_frames(kp, rate, rng)              whole frames missing (NaN; T stays)
    remove_frames(kp, rate, rng)            whole frames taken out (the sequence gets shorter)
    resample_frames(kp, n_frames)           another frame rate or length T, linear in time
    random_similarity(kp, rng, ...)         rotation (3-D for D = 3), uniform scale and translation
    random_rotation(rng, d)                 a uniform random rotation matrix [d, d]
    interpolate_gaps(x, missing)            fill missing positions linearly in time, in place
"""

from __future__ import annotations

import numpy as np


def mean_link_length(keypoints: np.ndarray, links: np.ndarray) -> float:
    """Mean over frames and links of the distance between linked keypoints.

    keypoints [T, K, D]; links [E, 2] (rows with -1 are padding)."""
    links = links[(links >= 0).all(1)]
    if len(links) == 0:
        raise ValueError("no links given")
    d = np.linalg.norm(keypoints[:, links[:, 0]] - keypoints[:, links[:, 1]], axis=-1)
    return float(np.nanmean(d))


def add_noise(
    keypoints: np.ndarray, sigma: float, link_scale: float, rng: np.random.Generator
) -> np.ndarray:
    """Add N(0, (sigma * link_scale)^2) to every coordinate; NaN stays NaN."""
    if sigma < 0:
        raise ValueError(f"noise sigma must be >= 0, got {sigma}")
    noise = rng.normal(0.0, sigma * link_scale, size=keypoints.shape)
    return (keypoints + noise).astype(keypoints.dtype)


def drop_keypoints(
    keypoints: np.ndarray, rate: float, rng: np.random.Generator, n_keypoints: int | None = None
) -> np.ndarray:
    """Set each (frame, keypoint) of the first `n_keypoints` to NaN with probability `rate`.

    A keypoint keeps at least two frames, so it stays identifiable."""
    if not 0 <= rate < 1:
        raise ValueError(f"missing rate must be in [0, 1), got {rate}")
    out = keypoints.copy()
    t, k = keypoints.shape[-3], keypoints.shape[-2]
    k = k if n_keypoints is None else n_keypoints
    lost = rng.random(keypoints.shape[:-3] + (t, k)) < rate
    keep = np.argsort(rng.random(lost.shape), axis=-2)[..., :2, :]  # two random frames each
    np.put_along_axis(lost, keep, False, axis=-2)
    view = out[..., :k, :]
    view[lost] = np.nan
    return out


def remove_frames(keypoints: np.ndarray, rate: float, rng: np.random.Generator) -> np.ndarray:
    """Take each frame out with probability `rate` (at least 16 frames are kept): T shrinks."""
    if not 0 <= rate < 1:
        raise ValueError(f"frame drop rate must be in [0, 1), got {rate}")
    t = keypoints.shape[-3]
    keep = rng.random(t) >= rate
    if keep.sum() < min(16, t):
        keep[np.sort(rng.choice(t, size=min(16, t), replace=False))] = True
    return keypoints[..., keep, :, :].copy()


def drop_frames(keypoints: np.ndarray, rate: float, rng: np.random.Generator) -> np.ndarray:
    """keypoints [T, K, D] with each whole frame missing (NaN) with probability `rate`; at
    least 16 frames (all of a shorter clip) stay. T does not change (`remove_frames` cuts)."""
    t = keypoints.shape[0]
    lost = rng.random(t) < rate
    if (~lost).sum() < min(16, t):
        lost[rng.choice(t, size=min(16, t), replace=False)] = False
    out = keypoints.copy()
    out[lost] = np.nan
    return out


def resample_frames(keypoints: np.ndarray, n_frames: int) -> np.ndarray:
    """Linear interpolation in time to `n_frames` frames (another frame rate or length)."""
    if n_frames < 2:
        raise ValueError(f"n_frames must be >= 2, got {n_frames}")
    t = keypoints.shape[-3]
    pos = np.linspace(0, t - 1, n_frames)
    lo = np.floor(pos).astype(int)
    hi = np.minimum(lo + 1, t - 1)
    w = (pos - lo)[:, None, None]
    a = np.take(keypoints, lo, axis=-3)
    b = np.take(keypoints, hi, axis=-3)
    return (a * (1 - w) + b * w).astype(keypoints.dtype)


def random_rotation(rng: np.random.Generator, d: int = 2) -> np.ndarray:
    """A rotation [d, d] uniform over the rotations of the plane (d = 2: one angle) or of space
    (d = 3: the QR decomposition of a Gaussian matrix with its signs fixed, det +1)."""
    if d == 2:
        angle = rng.uniform(0, 2 * np.pi)
        c, s = np.cos(angle), np.sin(angle)
        return np.array([[c, -s], [s, c]])
    if d != 3:
        raise ValueError(f"rotations of {d}-D keypoints are not supported; D is 2 or 3")
    q, r = np.linalg.qr(rng.normal(size=(3, 3)))
    q = q * np.sign(np.diag(r))  # Haar-uniform over O(3)
    if np.linalg.det(q) < 0:
        q[:, 0] = -q[:, 0]  # a reflection made a rotation: still uniform over SO(3)
    return q


def random_similarity(
    keypoints: np.ndarray,
    rng: np.random.Generator,
    scale_range: tuple[float, float] = (0.5, 2.0),
    shift: float = 1.0,
) -> np.ndarray:
    """Rotate by a uniform rotation (an angle in the plane, a 3-D rotation for D = 3), scale by
    a log-uniform factor, translate by up to `shift` along every axis."""
    d = keypoints.shape[-1]
    rot = random_rotation(rng, d)  # D = 2: one draw, as before 3-D keypoints existed
    scale = np.exp(rng.uniform(np.log(scale_range[0]), np.log(scale_range[1])))
    offset = rng.uniform(-shift, shift, size=d)
    return (keypoints @ (scale * rot).T + offset).astype(keypoints.dtype)


def interpolate_gaps(x: np.ndarray, missing: np.ndarray) -> np.ndarray:
    """Fill the positions `missing` [T, K] of x [T, K, D] in place by linear interpolation over
    time (the nearest value at the ends); each keypoint needs one frame that is not missing."""
    t = np.arange(x.shape[0])
    for i in np.flatnonzero(missing.any(axis=0)):  # one keypoint at a time: own valid frames
        ok = ~missing[:, i]
        for c in range(x.shape[-1]):
            x[~ok, i, c] = np.interp(t[~ok], t[ok], x[ok, i, c])
    return x
