"""Smooth random signals of an episode: end-effector path, posture references, link slides
and the path of a free base.

Frequencies are in cycles per episode, so the shape of the motion does not depend on T.
"""

from __future__ import annotations

import math

import numpy as np

ELEVATION_MAX = 1.0  # rad: spatial end-effector paths stay within this of the base's plane


def _phase(T: int) -> np.ndarray:
    return np.arange(T) / (T - 1)


def _waves(rng: np.random.Generator, T: int, amp, cycles, n: int = 2, count: int = 1):
    """`count` signals [T, count], each a sum of `n` sines that starts at zero.

    amp, cycles: (low, high) bounds of the amplitude and of the cycles per episode, scalars or
    arrays [count] (one pair per signal).
    """
    u = rng.random((4, n, count))
    lo, hi = (np.asarray(x, dtype=float) for x in amp)
    a = (lo + (hi - lo) * u[0]) * np.where(u[1] < 0.5, -1.0, 1.0)
    clo, chi = (np.asarray(x, dtype=float) for x in cycles)
    f = clo + (chi - clo) * u[2]
    phi = 2 * np.pi * u[3]
    arg = (2 * np.pi * f) * _phase(T)[:, None, None] + phi
    return (a * (np.sin(arg) - np.sin(phi))).sum(axis=1)


def motion(
    rng: np.random.Generator,
    T: int,
    base: np.ndarray,
    tip0: np.ndarray,
    reach: float,
    band: tuple[float, float],
    z0: np.ndarray,
    scale: float = 1.0,
) -> tuple[np.ndarray, np.ndarray]:
    """The end-effector path [T, 2] and the posture reference [T, nz] of one arm, in one draw.

    Path: polar about the base, starting at `tip0`; the radius passes a random signal (two
    sines, amplitude 0.6-1.4, 0.5-1.5 cycles) through a logistic squashing into the annulus
    `band` * reach (so it never leaves it), the angle is two slow sines (0.4-0.9 rad, 0.4-1.2
    cycles). Posture: z0 plus two sines per free hinge (0.45-0.75 rad each, 0.6-1.5 cycles).
    `scale` multiplies every amplitude (the same draws): below 1 the arm moves less about its
    start posture, its joints through smaller angles.
    """
    nz = len(z0)
    amp_lo = np.r_[0.6, 0.4, np.full(nz, 0.45)]
    amp_hi = np.r_[1.4, 0.9, np.full(nz, 0.75)]
    cyc_lo = np.r_[0.5, 0.4, np.full(nz, 0.6)]
    cyc_hi = np.r_[1.5, 1.2, np.full(nz, 1.5)]
    w = _waves(rng, T, (amp_lo, amp_hi), (cyc_lo, cyc_hi), n=2, count=nz + 2)
    w = w * scale if scale != 1.0 else w
    dx, dy = float(tip0[0] - base[0]), float(tip0[1] - base[1])
    r0, th0 = math.hypot(dx, dy), math.atan2(dy, dx)
    lo, hi = band[0] * reach, band[1] * reach
    x = min(max((r0 - lo) / (hi - lo), 1e-3), 1 - 1e-3)
    r = lo + (hi - lo) / (1.0 + np.exp(-(math.log(x / (1 - x)) + w[:, 0])))
    th = th0 + w[:, 1]
    path = np.empty((T, 2))
    path[:, 0] = base[0] + r * np.cos(th)
    path[:, 1] = base[1] + r * np.sin(th)
    return path, z0[None, :] + w[:, 2:]


def motion_3d(rng, T, base, tip0, reach, band, z0, scale=1.0) -> tuple[np.ndarray, np.ndarray]:
    """`motion` in space (its arguments, `tip0` [3]): the end-effector path [T, 3] and the
    posture reference [T, nz].

    Spherical about the base (at z = 0), starting at `tip0`: the radius squashed into `band` *
    reach as in `motion`, the azimuth two slow sines (0.4-0.9 rad, 0.4-1.2 cycles), the
    elevation two slow sines (0.3-0.6 rad, 0.4-1.2 cycles) passed through a tanh into
    +-`ELEVATION_MAX` (the path stays off the vertical through the base, where a base that
    turns about z would have to spin). Posture and `scale` as in `motion`.
    """
    nz = len(z0)
    amp_lo = np.r_[0.6, 0.4, 0.3, np.full(nz, 0.45)]
    amp_hi = np.r_[1.4, 0.9, 0.6, np.full(nz, 0.75)]
    cyc_lo = np.r_[0.5, 0.4, 0.4, np.full(nz, 0.6)]
    cyc_hi = np.r_[1.5, 1.2, 1.2, np.full(nz, 1.5)]
    w = _waves(rng, T, (amp_lo, amp_hi), (cyc_lo, cyc_hi), n=2, count=nz + 3)
    w = w * scale if scale != 1.0 else w
    rel = np.asarray(tip0, dtype=float) - np.r_[base[:2], 0.0]
    r0 = float(np.linalg.norm(rel))
    th0, el0 = math.atan2(rel[1], rel[0]), math.asin(max(-1.0, min(1.0, rel[2] / max(r0, 1e-12))))
    lo, hi = band[0] * reach, band[1] * reach
    x = min(max((r0 - lo) / (hi - lo), 1e-3), 1 - 1e-3)
    r = lo + (hi - lo) / (1.0 + np.exp(-(math.log(x / (1 - x)) + w[:, 0])))
    e = min(max(el0 / ELEVATION_MAX, -1 + 1e-3), 1 - 1e-3)
    th, el = th0 + w[:, 1], ELEVATION_MAX * np.tanh(math.atanh(e) + w[:, 2])
    path = np.empty((T, 3))
    path[:, 0] = base[0] + r * np.cos(el) * np.cos(th)
    path[:, 1] = base[1] + r * np.cos(el) * np.sin(th)
    path[:, 2] = r * np.sin(el)
    return path, z0[None, :] + w[:, 3:]


SLIDE_LAWS = ("sine", "waves")
#: law "sine": periods per episode of a sliding link (uniform); the files before 2026-12-18 had
#: (1.0, 2.0), the motion's own time scale (docs/results.md, "The slides' period")
SLIDE_CYCLES = (4.0, 8.0)
#: how the hinges move: "track" (inverse kinematics follows a random tip path, the thesis'
#: way) | "joints" (each free hinge follows one sine of its own, forward kinematics only)
DRIVES = ("track", "joints")


def joint_sines(rng: np.random.Generator, T: int, z0: np.ndarray, scale: float = 1.0):
    """Hinge values [T, n] for the "joints" drive: each free hinge z0 plus one sine of its own
    (amplitude 0.3-0.8 rad times `scale`, 0.5-2 cycles per episode, random phase), starting at
    z0. One harmonic per hinge is the simplest periodic joint motion a machine makes; the
    distance across such a joint then changes almost as one harmonic too, as a slide's does."""
    n = len(z0)
    return z0[None, :] + _waves(rng, T, (0.3 * scale, 0.8 * scale), (0.5, 2.0), n=1, count=n)


def slide_schedule(
    rng: np.random.Generator,
    T: int,
    lengths: np.ndarray,
    amplitude: tuple[float, float],
    law: str = "sine",
    cycles: tuple[float, float] = SLIDE_CYCLES,
) -> np.ndarray:
    """Length changes [T, n] of the n spine links, summing to zero at every frame.

    law "sine" (the thesis' periodic lengths): one sine per link, equal amplitudes, one
    frequency (uniform in `cycles` per episode), phases spread evenly round the circle (in
    random order): the sines of n evenly spaced phases sum to zero, so the arm's total length
    stays constant.
    law "waves": each link's change is a sum of three sines of its own (0.5-2.5 cycles per
    episode, random amplitudes and phases), less the mean over the links so the total length
    still stays constant; scaled so that the link that swings least swings by the drawn
    amplitude. A prismatic joint of a real machine follows no single harmonic; a model that
    reads "one harmonic" as "slide" learns the law of the generator, not the joint.
    """
    n = len(lengths)
    c = rng.uniform(*amplitude) * float(np.max(lengths))
    if law == "waves":
        return _wave_slides(rng, T, np.asarray(lengths, dtype=float), c)
    if law != "sine":
        raise ValueError(f"slide law '{law}' is not one of {list(SLIDE_LAWS)}")
    f = rng.uniform(*cycles)
    phi = rng.uniform(0, 2 * np.pi)
    order = rng.permutation(n)
    s = _phase(T)
    ds = c * np.sin(2 * np.pi * f * s[:, None] + phi + 2 * np.pi * order[None, :] / n)
    return ds - ds.mean(axis=1, keepdims=True)  # remove the rounding residue of the sum


#: "waves" slides: the largest swing of a link, as a fraction of the shortest link
WAVE_SLIDE_MAX = 0.5


def _wave_slides(rng: np.random.Generator, T: int, lengths: np.ndarray, c: float) -> np.ndarray:
    """The "waves" law: the first of up to 20 draws whose largest swing stays within
    WAVE_SLIDE_MAX of the shortest link (so no link comes near zero length), else the last
    draw scaled down to that bound."""
    n = len(lengths)
    cap = WAVE_SLIDE_MAX * float(np.min(lengths))
    for _ in range(20):
        w = _waves(rng, T, (0.5, 1.0), (0.5, 2.5), n=3, count=n)
        w = w - w.mean(axis=1, keepdims=True)
        half = 0.5 * np.ptp(w, axis=0)
        w = w * (c / max(float(half.min()), 1e-12))
        if float(np.abs(w).max()) <= cap:
            return w
    return w * (cap / float(np.abs(w).max()))


def base_path(
    rng: np.random.Generator, T: int, reach: float, amplitude: float, yaw: float
) -> np.ndarray:
    """Offsets [T, 3] (dx, dy, dyaw) of a free base from its start pose, zero at frame 0.

    Two slow sines per coordinate (0.3-1.0 cycles), scaled so that the base moves at most
    `amplitude` * reach away from its start and turns at most `yaw` rad.
    """
    w = _waves(rng, T, (0.5, 1.0), (0.3, 1.0), n=2, count=3)
    xy = w[:, :2] * (amplitude * reach / max(float(np.hypot(*w[:, :2].T).max()), 1e-12))
    turn = w[:, 2] * (yaw / max(float(np.abs(w[:, 2]).max()), 1e-12))
    return np.column_stack([xy, turn])
