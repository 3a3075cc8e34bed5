"""`augment`: fresh corruption of every training batch, in torch, for the models that read raw
keypoints (relational): noise, missing keypoints, a similarity, removed keypoints, merged
scenes and a camera's view, drawn from the DataModule's own generator. The transformer, which
reads features, takes removed keypoints (through its mask). The options share their meaning and scale with `corrupt`
(structure_learning/data/corruption.py), applied once, in numpy.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import torch

from arms.camera import CameraView, axes
from structure_learning.data.corruption import CameraRange, any_set, check_ranges, options_from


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
    # whose inputs are computed once, can use them too; corruption.turned_copies); not part of
    # `active`
    copies: int = 0
    seed: int = field(default=0)

    def __post_init__(self) -> None:
        check_ranges(self, "augment", at_least_zero=("noise",))
        if isinstance(self.copies, bool) or int(self.copies) != self.copies or self.copies < 0:
            raise ValueError(f"augment.copies must be a whole number >= 0, got {self.copies}")
        check_ranges(self, "augment", fractions=("merge",), rates=("missing", "remove"))

    @property
    def active(self) -> bool:
        return any_set(self, ("noise", "missing", "similarity", "remove", "merge"))


def augment(cfg=None, **extra) -> Augment:
    return options_from(Augment, cfg, **extra)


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
    seen = torch.isfinite(keypoints).all(-1) & mask[:, :, None]  # [B, K, T]
    centre, reach = _extent(keypoints, seen)
    chosen, partner, rot, direction, gap = _draw_merge(
        b, keypoints.shape[-1], rate, generator, True
    )
    other = _turn(keypoints[partner] - centre[partner][:, None, None], rot)
    other = (
        other + _place(centre, reach, partner, direction, gap).to(keypoints.dtype)[:, None, None]
    )
    joined = mask[partner] & chosen[:, None]
    other = torch.where(joined[:, :, None, None], other, torch.full_like(other, torch.nan))
    adj = _joined_adjacency(adjacency, partner, joined)
    return torch.cat([keypoints, other], 1), torch.cat([mask, joined], 1), adj


def _extent(x: torch.Tensor, seen: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """Centre [B, D] and radius [B] of the ball about it that holds the positions x [B, K, T,
    D] where seen [B, K, T]."""
    x = torch.where(seen[..., None], x, torch.zeros_like(x))
    count = seen.sum((1, 2)).clamp(min=1)[:, None]
    centre = x.sum((1, 2)) / count
    reach = torch.where(seen, (x - centre[:, None, None]).norm(dim=-1), 0.0).amax((1, 2))
    return centre, reach


def _draw_merge(b: int, d: int, rate: float, generator: torch.Generator, turn: bool):
    """The draws of a merge of B scenes in D dimensions, in this order: which scenes get a
    partner (chosen [B]), its rotation (`turn` only), a direction [B, D] and a gap [B] in
    [0, 0.5). Returns (chosen, partner [B], rot or None, direction, gap)."""
    chosen = (torch.rand(b, generator=generator) < rate) & (b > 1)
    partner = torch.roll(torch.arange(b), -1)
    rot = _rotations(b, d, generator) if turn else None
    if d == 2:
        heading = torch.rand(b, generator=generator) * 2 * torch.pi
        direction = torch.stack([torch.cos(heading), torch.sin(heading)], -1)
    else:
        direction = torch.randn(b, d, generator=generator)
        direction = direction / direction.norm(dim=-1, keepdim=True).clamp(min=1e-12)
    gap = torch.rand(b, generator=generator) * 0.5
    return chosen, partner, rot, direction, gap


def _place(centre, reach, partner, direction, gap) -> torch.Tensor:
    """Where the partner's centre goes [B, D]: its ball and scene b's apart by the gap."""
    apart = (reach + reach[partner]) * (1.0 + gap)
    return centre + apart[:, None] * direction


def _joined_adjacency(adjacency: torch.Tensor, partner: torch.Tensor, joined: torch.Tensor):
    """[B, 2K, 2K]: each scene's links, then its partner's among the joined keypoints."""
    b, k = joined.shape
    adj = adjacency.new_zeros(b, 2 * k, 2 * k)
    adj[:, :k, :k] = adjacency
    adj[:, k:, k:] = adjacency[partner] * joined[:, :, None] * joined[:, None, :]
    return adj
