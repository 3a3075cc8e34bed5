"""Relational edge network: an object-level model built on invariant pairwise evidence.

Rigid links keep their lengths, and motion is equivariant to rotation and translation, so the
model reads the scene only through quantities that are invariant to rotation, translation and
scale: per pair (i, j), statistics of the distance d_ij(t) over time (coefficient of variation,
range, spread of log d), the radial and tangential parts of the relative velocity, the spectrum
of d_ij(t) pooled into a few bands, and the mean distance in a local unit (by default the two
ends' nearest-neighbour distances, so keypoints far away do not change it). These edge features
enter an MLP; message passing between edges that share a keypoint (edge -> node by a gated sum
and a max over the keypoint's nearest partners, node -> edge by symmetric sums and products)
and through third keypoints (edge -> edge over the third keypoints nearest to lying between the
pair's ends, gated by that geometric excess) gives every pair the context of its neighbourhood;
a linear layer reads a link logit off each edge. No positional input, so the model is
permutation-equivariant; every operation is symmetric in (i, j), so the logits are symmetric.
Frames where a keypoint is missing (NaN) are left out of its pairs' statistics. With the
neighbour limits the cost grows as K^2 (not K^3) in the number of keypoints K.

The dataclass defaults are the first version of the model (global mean aggregation over every
partner and every third keypoint, distances in units of the scene's RMS radius), so files saved
before the options existed load unchanged; conf/model/relational.yaml selects the current one.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch
from torch import nn

from structure_learning.views import rectify_plane

EPS = 1e-6
DISTANCE_SCALES = ("pair", "local", "scene")
AGGREGATIONS = ("gated", "mean")
VIEWS = ("plane", "rectify")
SUM_SCALE = 4.0  # gated sums are divided by this: about the number of partners a keypoint has
FEATURE_SCALE = 4.0  # the log-scaled evidence spans about [-12, 2]; bring it near unit size


@dataclass
class RelationalConfig:
    hidden: int = 64  # width of edge and node embeddings
    message_layers: int = 3  # rounds of edge -> node -> edge message passing
    spectral_bands: int = 8  # bands the spectrum of d_ij(t) is pooled into
    dropout: float = 0.0
    # The defaults of the two fields below are those of the first version, so checkpoints
    # saved before the fields existed load unchanged; conf/model/relational.yaml sets the
    # current choices. The unit of the mean-distance feature: "pair", the geometric mean of
    # the two ends' nearest-neighbour distances (local: keypoints far away do not change it),
    # "local", the scene's mean nearest-neighbour distance (about one link, whatever the number
    # of links or arms, but every keypoint moves it), or "scene", the RMS radius of the scene
    # (shrinks as arms get longer).
    distance_scale: str = "scene"
    # how a node gathers its edges and an edge its triangles: "gated" (a learned gate per edge,
    # summed: independent of the number of keypoints) or "mean"
    aggregation: str = "mean"
    # third keypoints per pair in the triangle layers: the M with the smallest geometric excess
    # (cost grows as K^2 M instead of K^3); 0 = all of them
    triangle_neighbours: int = 0
    # partners a keypoint gathers messages from: its M nearest (mean distance); 0 = all. Keeps
    # the evidence local: keypoints far away (another arm, the far end of this one) stay out
    node_neighbours: int = 0
    # widths of the spectral bands: "linear" (equal) or "log" (the lowest bins resolved)
    spectral_spacing: str = "linear"
    # lags, as fractions of the clip length T, of the linear-prediction residuals of the
    # length d_ij(t) (see `prediction_residual`); () = none, as in the first version
    prediction_lags: tuple[float, ...] = ()
    # what the model assumes of the view of planar [.., 2] input: "plane", the positions are
    # the plane of motion (as in the first version); "rectify", a camera may have seen the
    # plane at a tilt or in perspective, so each scene is first mapped back onto its plane
    # (structure_learning/views.py: the homography under which the near pairs are most rigid).
    # 3-D input is used as it is (every feature is invariant to rotations in 3-D).
    view: str = "plane"

    def __post_init__(self) -> None:
        if self.view not in VIEWS:
            raise ValueError(f"view must be one of {', '.join(VIEWS)}, not {self.view!r}")
        self.prediction_lags = tuple(float(x) for x in self.prediction_lags)
        if any(not 0.0 < x < 0.5 for x in self.prediction_lags):
            raise ValueError(
                f"prediction_lags are fractions of T in (0, 0.5), not {list(self.prediction_lags)}"
            )
        if self.spectral_spacing not in ("linear", "log"):
            raise ValueError(
                f"spectral_spacing must be linear or log, not {self.spectral_spacing!r}"
            )
        if self.aggregation not in AGGREGATIONS:
            raise ValueError(
                f"aggregation must be one of {', '.join(AGGREGATIONS)}, not {self.aggregation!r}"
            )
        if self.distance_scale not in DISTANCE_SCALES:
            raise ValueError(
                f"distance_scale must be one of {', '.join(DISTANCE_SCALES)}, "
                f"not {self.distance_scale!r}"
            )


def _masked_mean(x: torch.Tensor, w: torch.Tensor, dim: int = -1) -> torch.Tensor:
    return (x * w).sum(dim) / w.sum(dim).clamp(min=1.0)


def pair_evidence(
    keypoints: torch.Tensor,
    mask: torch.Tensor,
    bands: int = 8,
    distance_scale: str = "local",
    spacing: str = "linear",
    lags: tuple[float, ...] = (),
) -> torch.Tensor:
    """Invariant features of every keypoint pair.

    keypoints: [B, K, T, D] (D = 2 or 3), NaN where a keypoint is missing in a frame (any units)
    mask:      [B, K] bool, True for real keypoints
    returns    [B, K, K, 8 + bands + len(lags)]
    """
    return pair_geometry(keypoints, mask, bands, distance_scale, spacing, lags)[0]


def pair_geometry(
    keypoints: torch.Tensor,
    mask: torch.Tensor,
    bands: int = 8,
    distance_scale: str = "local",
    spacing: str = "linear",
    lags: tuple[float, ...] = (),
) -> tuple[torch.Tensor, torch.Tensor]:
    """(pair_evidence [B, K, K, 8 + bands + len(lags)], mean distance of every pair [B, K, K]),
    from positions [B, K, T, D] in any dimension D (distances and speeds do not care).

    Each unordered pair is computed once. The scene is centred and scaled in float64 and the
    pair differences x_i - x_j taken in float64, so the relative precision of a distance does
    not depend on how far the pair is from the scene's centre; the statistics that follow are
    float32 (a rigid pair's CV stays near 1e-7, below the 1e-5 floor of its log)."""
    b, k, t, _ = keypoints.shape
    out_dtype = keypoints.dtype if keypoints.dtype.is_floating_point else torch.float32
    keypoints = keypoints.double()
    seen = torch.isfinite(keypoints).all(-1) & mask[:, :, None]  # [B, K, T]
    x = torch.where(seen[..., None], keypoints, torch.zeros_like(keypoints))
    w = seen.double()
    # Scene normalisation (translation and scale), over every seen keypoint and frame.
    centre = (x * w[..., None]).sum((1, 2)) / w.sum((1, 2)).clamp(min=1.0)[:, None]  # [B, D]
    x = (x - centre[:, None, None]) * w[..., None]
    scale = ((x**2).sum(-1) * w).sum((1, 2)) / w.sum((1, 2)).clamp(min=1.0)
    x = x / scale.clamp(min=EPS).sqrt()[:, None, None, None]

    iu, ju = torch.triu_indices(k, k, offset=1, device=keypoints.device)
    diff64 = x[:, iu] - x[:, ju]  # [B, P, T, 2], P = K (K - 1) / 2
    diff = diff64.float()
    w = w.float()
    pw = w[:, iu] * w[:, ju]  # [B, P, T] both keypoints seen
    d = (diff.pow(2).sum(-1) + EPS**2).sqrt()  # [B, P, T]
    mean_d = _masked_mean(d, pw)
    std_d = _masked_mean((d - mean_d[..., None]) ** 2, pw).sqrt()
    big = torch.finfo(d.dtype).max
    d_max = torch.where(pw > 0, d, torch.full_like(d, -big)).amax(-1)
    d_min = torch.where(pw > 0, d, torch.full_like(d, big)).amin(-1)
    spread = ((d_max - d_min) / mean_d.clamp(min=EPS)).clamp(min=0.0)
    full_d = _symmetric(mean_d[..., None], k, iu, ju)[..., 0]  # [B, K, K], 0 on the diagonal
    if distance_scale in ("local", "pair"):
        k_eye = torch.eye(k, dtype=torch.bool, device=d.device)
        valid = mask[:, :, None] & mask[:, None, :] & ~k_eye
        nearest = torch.where(valid, full_d, torch.full_like(full_d, big)).amin(-1)  # [B, K]
        has = valid.any(-1)
        nearest = torch.where(has, nearest, torch.ones_like(nearest)).clamp(min=EPS)
    if distance_scale == "local":  # in units of the scene's mean nearest-neighbour distance
        typical = _masked_mean(torch.where(has, nearest, torch.zeros_like(nearest)), has.float())
        unit_d = mean_d / typical.clamp(min=EPS)[:, None]
    elif distance_scale == "pair":  # in units of each end's own nearest-neighbour distance
        unit_d = mean_d / (nearest[:, iu] * nearest[:, ju]).sqrt()
    else:
        unit_d = mean_d
    log_d = d.clamp(min=EPS).log()
    log_mean = _masked_mean(log_d, pw)
    log_std = _masked_mean((log_d - log_mean[..., None]) ** 2, pw).sqrt()

    # Relative velocity between consecutive frames where the pair is seen in both.
    sw = pw[..., 1:] * pw[..., :-1]  # [B, P, T-1]
    dv = diff[..., 1:, :] - diff[..., :-1, :]  # [B, P, T-1, 2]
    unit = diff[..., :-1, :] / d[..., :-1, None]
    radial = (dv * unit).sum(-1)  # change of length
    total = dv.pow(2).sum(-1)
    tangential = (total - radial**2).clamp(min=0.0).sqrt()
    radial_speed = _masked_mean(radial.abs(), sw) / mean_d.clamp(min=EPS)
    tangential_speed = _masked_mean(tangential, sw) / mean_d.clamp(min=EPS)
    radial_share = radial_speed / (radial_speed + tangential_speed + EPS)

    # Spectrum of the relative length change, pooled into bands of the rfft bins.
    rel = (d / mean_d[..., None].clamp(min=EPS) - 1.0) * pw
    power = torch.fft.rfft(rel, dim=-1).abs().pow(2) / t  # [B, P, T//2+1]
    edges = band_edges(power.shape[-1], bands, spacing).to(d.device)
    spectrum = torch.stack(
        [power[..., edges[i] : max(edges[i + 1], edges[i] + 1)].mean(-1) for i in range(bands)],
        -1,
    )
    stats = torch.stack(
        [
            unit_d.clamp(min=EPS).log(),
            (std_d / mean_d.clamp(min=EPS) + 1e-5).log(),
            (spread + 1e-5).log(),
            (log_std + 1e-5).log(),
            (radial_speed + 1e-5).log(),
            (tangential_speed + 1e-5).log(),
            radial_share,
            pw.mean(-1),  # fraction of frames where the pair is seen
        ],
        -1,
    )
    parts = [stats, (spectrum + 1e-8).log()]
    if lags:
        d64 = (diff64.pow(2).sum(-1) + EPS**2).sqrt()
        residual = [prediction_residual(d64, pw.double(), lag) for lag in lags]
        parts.append((torch.stack(residual, -1).float() + 1e-6).log())
    features = torch.cat(parts, -1)  # [B, P, F]
    return _symmetric(features, k, iu, ju).to(out_dtype), full_d


def prediction_residual(y: torch.Tensor, w: torch.Tensor, lag: float) -> torch.Tensor:
    """Share of the variance of y(t + h) + y(t - h) that the best linear recurrence
    a y(t) + b leaves unexplained, h = max(1, round(lag T)): [...] from y and weights w [..., T].

    The recurrence holds exactly for a constant and for one harmonic of any frequency and phase
    (a = 2 cos(omega h)), so it is about 0 for a link whose length is driven by one slide and
    large for a pair whose distance mixes several joints. Frames count where all three of
    t - h, t, t + h are seen; with fewer than three such frames (or no variance) it is 1."""
    t = y.shape[-1]
    h = max(1, int(round(lag * t)))
    if t <= 2 * h:
        return torch.ones_like(y[..., 0])
    ww = w[..., 2 * h :] * w[..., h:-h] * w[..., : -2 * h]
    z = y[..., 2 * h :] + y[..., : -2 * h]
    m = y[..., h:-h]
    n = ww.sum(-1)
    zc = z - _masked_mean(z, ww)[..., None]
    mc = m - _masked_mean(m, ww)[..., None]
    czz = (ww * zc * zc).sum(-1)
    cmm = (ww * mc * mc).sum(-1)
    cmz = (ww * mc * zc).sum(-1)
    residual = (czz - cmz**2 / cmm.clamp(min=1e-300)).clamp(min=0.0)
    share = residual / czz.clamp(min=1e-300)
    ok = (n >= 3) & (czz > 1e-24 * n.clamp(min=1.0))
    return torch.where(ok, share.clamp(max=1.0), torch.ones_like(share))


def band_edges(n_bins: int, bands: int, spacing: str = "linear") -> torch.Tensor:
    """Edges [bands + 1] of the rfft bins pooled into each band. "linear": equal widths from
    bin 0; "log": geometric widths from bin 1 (the mean-free signal has no DC), so the few
    lowest bins, where motion of a few cycles per episode lives, get bands of their own."""
    if spacing == "log":
        edges = torch.logspace(0, float(np.log10(max(n_bins, 2))), bands + 1).round().long()
        return edges.clamp(max=max(n_bins - 1, 0))  # every band starts at a real bin
    return torch.linspace(0, n_bins, bands + 1).long()


def _symmetric(values: torch.Tensor, k: int, iu: torch.Tensor, ju: torch.Tensor) -> torch.Tensor:
    """[B, P, F] values of the pairs i < j -> [B, K, K, F], symmetric, zero on the diagonal."""
    out = values.new_zeros(values.shape[0], k, k, values.shape[-1])
    out[:, iu, ju] = values
    out[:, ju, iu] = values
    return out


def _mlp(inp: int, hidden: int, out: int, dropout: float) -> nn.Sequential:
    return nn.Sequential(
        nn.Linear(inp, hidden), nn.GELU(), nn.Dropout(dropout), nn.Linear(hidden, out)
    )


class MessageLayer(nn.Module):
    """Edge -> node (gated sum or mean, and max) -> edge, symmetric in the edge's two ends.

    `gated` sums the edges of a node weighted by a learned gate in [0, 1] per edge, so a node
    counts its rigid or near partners whatever the number of keypoints in the scene (a mean
    would dilute them as K grows); `mean` is the masked mean."""

    def __init__(self, hidden: int, dropout: float, aggregation: str = "gated"):
        super().__init__()
        self.aggregation = aggregation
        if aggregation == "gated":
            self.select = nn.Linear(hidden, 1)
            self.value = nn.Linear(hidden, hidden)
        self.node = _mlp(2 * hidden, hidden, hidden, dropout)
        self.edge = _mlp(3 * hidden, hidden, hidden, dropout)
        self.norm = nn.LayerNorm(hidden)

    def forward(self, e: torch.Tensor, pair_mask: torch.Tensor) -> torch.Tensor:
        # e: [B, K, K, H]; pair_mask: [B, K, K] (valid i != j)
        m = pair_mask[..., None].float()
        if self.aggregation == "gated":
            gate = torch.sigmoid(self.select(e)) * m
            mean = (gate * self.value(e)).sum(2) / SUM_SCALE
        else:
            mean = (e * m).sum(2) / m.sum(2).clamp(min=1.0)
        low = torch.finfo(e.dtype).min
        top = torch.where(m > 0, e, torch.full_like(e, low)).amax(2)
        top = torch.where(m.sum(2) > 0, top, torch.zeros_like(top))
        n = self.node(torch.cat([mean, top], -1))  # [B, K, H]
        ni, nj = n[:, :, None], n[:, None, :]
        update = self.edge(torch.cat([e, ni + nj, ni * nj], -1))
        return self.norm(e + update)


class TriangleLayer(nn.Module):
    """Edge -> edge through every third keypoint k: (i, k) and (k, j) tell about (i, j).

    The message of k is the product of projections of e_ik and e_kj, gated per channel by the
    geometric excess (D_ik + D_kj - D_ij) / D_ij of the mean distances: a pair whose two ends
    are both tied to a keypoint lying between them is rarely a link itself.
    """

    def __init__(self, hidden: int, dropout: float, aggregation: str = "gated"):
        super().__init__()
        self.aggregation = aggregation
        if aggregation == "gated":
            self.select = nn.Linear(hidden, 1)
        self.proj = nn.Linear(hidden, hidden)
        self.gate = nn.Linear(1, hidden)
        self.edge = _mlp(2 * hidden, hidden, hidden, dropout)
        self.norm = nn.LayerNorm(hidden)

    def forward(self, e: torch.Tensor, pair_mask: torch.Tensor, excess: torch.Tensor, near=None):
        # e: [B, K, K, H]; pair_mask: [B, K, K]; excess: [B, K, K, K] indexed (i, j, k);
        # near: None (every third keypoint) or (index, excess, valid), each [B, K, K, M]: the M
        # third keypoints of each pair with the smallest excess (see `nearest_thirds`)
        m = pair_mask.float()
        a = self.proj(e) * m[..., None]  # [B, K, K, H]
        if near is not None:
            return self._sparse(e, a, *near)
        w = m[:, :, None, :] * m.transpose(1, 2)[:, None, :, :]  # [B, i, j, k]: ik and kj valid
        g = torch.sigmoid(self.gate(excess[..., None])) * w[..., None]  # [B, i, j, k, H]
        if self.aggregation == "gated":  # a sum over the third keypoints each edge selects
            a = a * torch.sigmoid(self.select(e))
            t = torch.einsum("bikh,bjkh,bijkh->bijh", a, a, g) / SUM_SCALE
        else:
            t = torch.einsum("bikh,bjkh,bijkh->bijh", a, a, g)
            t = t / w.sum(-1).clamp(min=1.0)[..., None]
        return self.norm(e + self.edge(torch.cat([e, t], -1)))

    def _sparse(self, e, a, index, excess, valid):
        b, k, _, h = a.shape
        if self.aggregation == "gated":
            a = a * torch.sigmoid(self.select(e))
        # rows of a flattened to [B K K, H]: (b, i, k) -> (b K + i) K + k; indexing (not gather
        # on an expanded view) keeps the backward pass at the size of `a`
        flat = a.reshape(b * k * k, h)
        row = torch.arange(b, device=a.device)[:, None, None, None] * k
        i = torch.arange(k, device=a.device)[None, :, None, None]
        j = torch.arange(k, device=a.device)[None, None, :, None]
        a_ik = flat[((row + i) * k + index).reshape(-1)].reshape(*index.shape, h)  # a[b, i, idx]
        a_jk = flat[((row + j) * k + index).reshape(-1)].reshape(*index.shape, h)  # a[b, j, idx]
        g = torch.sigmoid(self.gate(excess[..., None])) * valid[..., None]
        t = (a_ik * a_jk * g).sum(3)
        if self.aggregation == "gated":
            t = t / SUM_SCALE
        else:
            t = t / valid.sum(-1).clamp(min=1.0)[..., None]
        return self.norm(e + self.edge(torch.cat([e, t], -1)))


def nearest_thirds(excess: torch.Tensor, pair_mask: torch.Tensor, m: int):
    """For every pair (i, j), the `m` third keypoints k with the smallest geometric excess (the
    ones nearest to lying between i and j): (index, excess clamped at 10, valid), each
    [B, K, K, m]. `excess` is unclamped, so exact ties (which would make the choice depend on
    the keypoint order) do not happen in practice."""
    w = pair_mask[:, :, None, :] & pair_mask.transpose(1, 2)[:, None, :, :]  # ik and kj valid
    big = torch.finfo(excess.dtype).max
    ranked = torch.where(w, excess, torch.full_like(excess, big))
    value, index = torch.topk(ranked, m, dim=-1, largest=False)
    valid = (value < big).to(excess.dtype)
    return index, torch.where(value < big, value.clamp(max=10.0), torch.zeros_like(value)), valid


def nearest_partners(distance: torch.Tensor, pair_mask: torch.Tensor, m: int) -> torch.Tensor:
    """[B, K, K] bool: j is among the `m` keypoints nearest to i (mean distance), i != j."""
    big = torch.finfo(distance.dtype).max
    ranked = torch.where(pair_mask, distance, torch.full_like(distance, big))
    value, index = torch.topk(ranked, m, dim=-1, largest=False)
    near = torch.zeros_like(pair_mask).scatter_(-1, index, value < big)
    return near & pair_mask


def triangle_excess(keypoints: torch.Tensor, mask: torch.Tensor) -> torch.Tensor:
    """(D_ik + D_kj - D_ij) / D_ij of the mean pair distances D: [B, K, K, K] as (i, j, k)."""
    return excess_of(pair_geometry(keypoints, mask)[1])


def excess_of(dm: torch.Tensor, clamp: bool = True) -> torch.Tensor:
    """The geometric excess [B, K, K, K] (i, j, k) from mean pair distances dm [B, K, K]
    (clamped at 10 for the gates; unclamped for ranking, where the clamp would make ties)."""
    excess = dm[:, :, None, :] + dm.transpose(1, 2)[:, None, :, :] - dm[..., None]
    excess = excess / dm[..., None].clamp(min=EPS)
    return excess.clamp(max=10.0) if clamp else excess


class Relational(nn.Module):
    level = "object"
    inputs = ("keypoints", "mask")

    def __init__(self, config: RelationalConfig):
        super().__init__()
        self.config = config
        h = config.hidden
        inputs = 8 + config.spectral_bands + len(config.prediction_lags)
        self.embed = _mlp(inputs, h, h, config.dropout)
        self.layers = nn.ModuleList(
            MessageLayer(h, config.dropout, config.aggregation)
            for _ in range(config.message_layers)
        )
        self.triangles = nn.ModuleList(
            TriangleLayer(h, config.dropout, config.aggregation)
            for _ in range(config.message_layers)
        )
        self.out = nn.Linear(h, 1)

    def forward(self, keypoints: torch.Tensor, mask: torch.Tensor) -> torch.Tensor:
        # keypoints: [B, K, T, D] raw positions, D = 2 or 3 (NaN = missing); mask: [B, K]
        # -> logits [B, K, K]
        k = keypoints.shape[1]
        if self.config.view == "rectify" and keypoints.shape[-1] == 2:
            keypoints = rectify_plane(keypoints, mask)
        eye = torch.eye(k, dtype=torch.bool, device=mask.device)
        pair_mask = mask[:, :, None] & mask[:, None, :] & ~eye
        evidence, distance = pair_geometry(
            keypoints,
            mask,
            self.config.spectral_bands,
            self.config.distance_scale,
            self.config.spectral_spacing,
            self.config.prediction_lags,
        )
        e = self.embed(evidence / FEATURE_SCALE)
        excess = excess_of(distance, clamp=False)
        m = self.config.triangle_neighbours
        near = nearest_thirds(excess, pair_mask, m) if 0 < m < k - 2 else None
        excess = excess.clamp(max=10.0).to(e.dtype)
        m = self.config.node_neighbours
        gather = nearest_partners(distance, pair_mask, m) if 0 < m < k - 1 else pair_mask
        for layer, triangle in zip(self.layers, self.triangles):
            e = triangle(layer(e, gather), pair_mask, excess, near)
        logits = self.out(e).squeeze(-1)
        return 0.5 * (logits + logits.transpose(1, 2))
