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
neighbour limits the dense path (training, small scenes) costs K^2 memory and K^2 to K^3 time;
in inference from SPARSE_FROM keypoints on, `edge_logits` runs the same weights on an edge
list (each keypoint's CANDIDATES nearest partners, found with a k-d tree: cost ~K), and every
other pair is not linked.

The dataclass defaults are the first version of the model (global mean aggregation over every
partner and every third keypoint, distances in units of the scene's RMS radius), so files saved
before the options existed load unchanged; conf/model/relational.yaml selects the current one.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
import torch
from torch import nn

from structure_learning.models.candidates import candidate_pairs
from structure_learning.pairs import ordered_pair_mask
from structure_learning.views import (
    FLAT_BELOW,
    PROJECTED_FROM,
    out_of_plane,
    planar_excess,
    rectify_plane,
)

EPS = 1e-6
DISTANCE_SCALES = ("pair", "local", "scene")
AGGREGATIONS = ("gated", "mean")
VIEWS = ("plane", "rectify")
SUM_SCALE = 4.0  # gated sums are divided by this: about the number of partners a keypoint has
FEATURE_SCALE = 4.0  # the log-scaled evidence spans about [-12, 2]; bring it near unit size
# Inference on large scenes (`Relational.edge_logits`): from SPARSE_FROM keypoints on, each
# keypoint's CANDIDATES nearest partners (mean distance) are the only pairs that can be linked;
# both chosen by bench/scale.py and bench/sparse_check.py (docs/models.md, "Crowded scenes")
SPARSE_FROM = 32
CANDIDATES = 16
# A 2-D scene with a rigid part is read by the first and second sets together: the mean of
# their logits, but never more than SURE_MARGIN below the first set's own, so a link the first
# reads as sure (a rigid link of a planar mechanism, logit about 6-8) stays one whatever the
# second says, while the second still overrules the first's weak links (about 0-4 between
# independent rigid bars)
SURE_MARGIN = 4.0
NOT_LINKED = -1.0e4  # the logit of a pair off the candidate edges: probability 0 in float32


@dataclass
class RelationalConfig:
    hidden: int = 64  # width of edge and node embeddings
    message_layers: int = 3  # rounds of edge -> node -> edge message passing
    spectral_bands: int = 8  # bands the spectrum of d_ij(t) is pooled into
    dropout: float = 0.0
    # The unit of the mean-distance feature: "pair", the geometric mean of
    # the two ends' nearest-neighbour distances (local: keypoints far away do not change it),
    # "local", the scene's mean nearest-neighbour distance (about one link, whatever the number
    # of links or arms, but every keypoint moves it), or "scene", the RMS radius of the scene
    # (shrinks as arms get longer).
    distance_scale: str = "pair"
    # how a node gathers its edges and an edge its triangles: "gated" (a learned gate per edge,
    # summed: independent of the number of keypoints) or "mean"
    aggregation: str = "gated"
    # third keypoints per pair in the triangle layers: the M with the smallest geometric excess
    # (cost grows as K^2 M instead of K^3); 0 = all of them
    triangle_neighbours: int = 6
    # partners a keypoint gathers messages from: its M nearest (mean distance); 0 = all. Keeps
    # the evidence local: keypoints far away (another arm, the far end of this one) stay out
    node_neighbours: int = 5
    # widths of the spectral bands: "linear" (equal) or "log" (the lowest bins resolved)
    spectral_spacing: str = "log"
    # lags, as fractions of the clip length T, of the linear-prediction residuals of the
    # length d_ij(t) (see `prediction_residual`): about 0 where one harmonic drives it (a
    # slide), large where several joints mix; () = none
    prediction_lags: tuple[float, ...] = (0.03125, 0.0625, 0.125)
    # what the model assumes of the view of planar [.., 2] input: "plane", the positions are
    # the plane of motion; "rectify", a camera may have seen the
    # plane at a tilt or in perspective, so each scene is first mapped back onto its plane
    # (structure_learning/views.py: the homography under which the near pairs are most rigid).
    # The map has no weights, and the training scenes of the generator are in plane
    # coordinates, so it runs where the model is used (eval mode: validation, test, predict),
    # not on training batches, where its search would cost more than the network.
    # 3-D input is used as it is (every feature is invariant to rotations in 3-D).
    view: str = "rectify"
    # a second set of the same network's weights for the 2-D scenes that no view makes rigid
    # (3-D motion seen through one camera: `views.planar_excess` above `views.PROJECTED_FROM`);
    # the other 2-D scenes, those with a rigid part, are read by both sets (`SURE_MARGIN`:
    # under tracker noise the cue cannot tell a planar mechanism from 3-D motion with a link
    # parallel to the image, and only the second set knows independent movers), but crowded
    # ones (`SPARSE_FROM` keypoints or more: the first set's alone, one network); 3-D
    # input unless `spatial` goes through the first set. Its weights come from another trained
    # file (`structure-learning join`); training never sets it (needs view "rectify", which
    # finds the scenes' rigid parts)
    projected: bool = False
    # a third set for 3-D scenes, trained on spatial arms, bodies and independent movers in
    # 3-D, so it does not read every scene as one object as the first set does; only a planar
    # mechanism seen in 3-D (its keypoints in one plane, `views.out_of_plane` below
    # `views.FLAT_BELOW`, with a rigid part by the cue of `projected`) keeps the first set.
    # Joined like `projected`, never trained
    spatial: bool = False

    def __post_init__(self) -> None:
        if self.view not in VIEWS:
            raise ValueError(f"view must be one of {', '.join(VIEWS)}, not {self.view!r}")
        if self.projected and self.view != "rectify":
            raise ValueError("projected=true needs view 'rectify'")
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


def pair_evidence(keypoints: torch.Tensor, mask: torch.Tensor, *options, **named) -> torch.Tensor:
    """Invariant features of every keypoint pair, [B, K, K, 8 + bands + len(lags)]: the
    evidence of `pair_geometry` (same arguments) without the mean distances.

    keypoints: [B, K, T, D] (D = 2 or 3), NaN where a keypoint is missing in a frame (any units)
    mask:      [B, K] bool, True for real keypoints
    """
    return pair_geometry(keypoints, mask, *options, **named)[0]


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
    x, w = normalised_scene(keypoints, mask)
    iu, ju = torch.triu_indices(k, k, offset=1, device=keypoints.device)
    mean_d, rest = pair_statistics(x, w, iu, ju, bands, spacing, lags)
    full_d = _symmetric(mean_d[..., None], k, iu, ju)[..., 0]  # [B, K, K], 0 on the diagonal
    nearest = has = None
    if distance_scale in ("local", "pair"):
        big = torch.finfo(full_d.dtype).max
        valid = ordered_pair_mask(mask)
        nearest = torch.where(valid, full_d, torch.full_like(full_d, big)).amin(-1)  # [B, K]
        has = valid.any(-1)
    unit = unit_log_distance(mean_d, distance_scale, nearest, has, iu, ju)
    features = torch.cat([unit[..., None], rest], -1)  # [B, P, F]
    return _symmetric(features, k, iu, ju).to(out_dtype), full_d


def normalised_scene(keypoints: torch.Tensor, mask: torch.Tensor):
    """Centre and scale the scene (translation and scale, over every seen keypoint and frame):
    keypoints [B, K, T, 2], mask [B, K] -> (x float64 [B, K, T, 2], zero where unseen;
    seen float64 [B, K, T])."""
    keypoints = keypoints.double()
    seen = torch.isfinite(keypoints).all(-1) & mask[:, :, None]  # [B, K, T]
    x = torch.where(seen[..., None], keypoints, torch.zeros_like(keypoints))
    w = seen.double()
    centre = (x * w[..., None]).sum((1, 2)) / w.sum((1, 2)).clamp(min=1.0)[:, None]  # [B, D]
    x = (x - centre[:, None, None]) * w[..., None]
    scale = ((x**2).sum(-1) * w).sum((1, 2)) / w.sum((1, 2)).clamp(min=1.0)
    return x / scale.clamp(min=EPS).sqrt()[:, None, None, None], w


#: the evidence of a pair, group by group, in the order of its columns: the weights of a trained
#: model (the shipped ones included) depend on this order, so a new group goes at the end
EVIDENCE_GROUPS = (
    "log_distance",  # 1: log mean distance in the unit of `distance_scale` (unit_log_distance)
    "length_variation",  # 3: log CV, log relative range, log std of the log distance
    "relative_speed",  # 2: log radial and log tangential speed, per mean distance
    "radial_share",  # 1: radial / (radial + tangential) speed
    "seen",  # 1: fraction of frames where both keypoints are seen
    "spectrum",  # bands: log power of the relative length change, pooled into bands
    "prediction_residuals",  # len(lags): log share a linear recurrence leaves unexplained
)


def pair_statistics(
    x: torch.Tensor,
    w: torch.Tensor,
    iu: torch.Tensor,
    ju: torch.Tensor,
    bands: int = 8,
    spacing: str = "linear",
    lags: tuple[float, ...] = (),
) -> tuple[torch.Tensor, torch.Tensor]:
    """The evidence of the pairs (iu[p], ju[p]) that does not depend on other pairs.

    x, w: `normalised_scene` [B, K, T, 2] and [B, K, T]; iu, ju: [P] keypoint indices.
    Returns (mean distance [B, P], the groups of EVIDENCE_GROUPS but the first, in order:
    [B, P, 7 + bands + len(lags)]); the first group, the log mean distance in a local unit,
    needs the nearest neighbours of the ends (`unit_log_distance`). Every output is computed
    pair by pair, so a subset of the pairs gets the values it has among all of them."""
    diff64 = x[:, iu] - x[:, ju]  # [B, P, T, 2]
    diff = diff64.float()
    w = w.float()
    pw = w[:, iu] * w[:, ju]  # [B, P, T] both keypoints seen
    d = (diff.pow(2).sum(-1) + EPS**2).sqrt()  # [B, P, T]
    mean_d = _masked_mean(d, pw)
    radial_speed, tangential_speed = relative_speeds(diff, d, mean_d, pw)
    groups = [
        length_variation(d, mean_d, pw),
        torch.stack([(radial_speed + 1e-5).log(), (tangential_speed + 1e-5).log()], -1),
        (radial_speed / (radial_speed + tangential_speed + EPS))[..., None],  # radial share
        pw.mean(-1)[..., None],  # fraction of frames where the pair is seen
        length_spectrum(d, mean_d, pw, bands, spacing),
    ]
    if lags:
        groups.append(prediction_residuals(diff64, pw, lags))
    return mean_d, torch.cat(groups, -1)


def length_variation(d: torch.Tensor, mean_d: torch.Tensor, pw: torch.Tensor) -> torch.Tensor:
    """How much each pair's distance d [B, P, T] varies where it is seen (pw): [B, P, 3] logs of
    its coefficient of variation, its range relative to the mean, the std of log d."""
    std_d = _masked_mean((d - mean_d[..., None]) ** 2, pw).sqrt()
    big = torch.finfo(d.dtype).max
    d_max = torch.where(pw > 0, d, torch.full_like(d, -big)).amax(-1)
    d_min = torch.where(pw > 0, d, torch.full_like(d, big)).amin(-1)
    spread = ((d_max - d_min) / mean_d.clamp(min=EPS)).clamp(min=0.0)
    log_d = d.clamp(min=EPS).log()
    log_mean = _masked_mean(log_d, pw)
    log_std = _masked_mean((log_d - log_mean[..., None]) ** 2, pw).sqrt()
    return torch.stack(
        [
            (std_d / mean_d.clamp(min=EPS) + 1e-5).log(),
            (spread + 1e-5).log(),
            (log_std + 1e-5).log(),
        ],
        -1,
    )


def relative_speeds(diff, d, mean_d, pw) -> tuple[torch.Tensor, torch.Tensor]:
    """(radial, tangential) mean speed [B, P] of each pair's relative position diff [B, P, T, D]
    between consecutive frames where the pair is seen in both, per mean distance."""
    sw = pw[..., 1:] * pw[..., :-1]  # [B, P, T-1]
    dv = diff[..., 1:, :] - diff[..., :-1, :]  # [B, P, T-1, D]
    unit = diff[..., :-1, :] / d[..., :-1, None]
    radial = (dv * unit).sum(-1)  # change of length
    total = dv.pow(2).sum(-1)
    tangential = (total - radial**2).clamp(min=0.0).sqrt()
    radial_speed = _masked_mean(radial.abs(), sw) / mean_d.clamp(min=EPS)
    tangential_speed = _masked_mean(tangential, sw) / mean_d.clamp(min=EPS)
    return radial_speed, tangential_speed


def length_spectrum(d, mean_d, pw, bands: int, spacing: str) -> torch.Tensor:
    """Log power [B, P, bands] of the relative length change d / mean - 1, its rfft bins pooled
    into `bands` (`band_edges`)."""
    t = d.shape[-1]
    rel = (d / mean_d[..., None].clamp(min=EPS) - 1.0) * pw
    power = torch.fft.rfft(rel, dim=-1).abs().pow(2) / t  # [B, P, T//2+1]
    edges = band_edges(power.shape[-1], bands, spacing).to(d.device)
    spectrum = torch.stack(
        [power[..., edges[i] : max(edges[i + 1], edges[i] + 1)].mean(-1) for i in range(bands)],
        -1,
    )
    return (spectrum + 1e-8).log()


def prediction_residuals(diff64: torch.Tensor, pw: torch.Tensor, lags) -> torch.Tensor:
    """Log [B, P, len(lags)] of `prediction_residual` of each pair's distance (in float64)."""
    d64 = (diff64.pow(2).sum(-1) + EPS**2).sqrt()
    residual = [prediction_residual(d64, pw.double(), lag) for lag in lags]
    return (torch.stack(residual, -1).float() + 1e-6).log()


def unit_log_distance(
    mean_d: torch.Tensor,
    distance_scale: str,
    nearest: torch.Tensor | None,
    has: torch.Tensor | None,
    iu: torch.Tensor,
    ju: torch.Tensor,
) -> torch.Tensor:
    """Log of the mean distances [B, P] of the pairs (iu, ju) in the unit of `distance_scale`,
    from each keypoint's nearest-neighbour distance `nearest` [B, K] and whether it has any
    partner `has` [B, K] (both unused for "scene")."""
    if distance_scale in ("local", "pair"):
        nearest = torch.where(has, nearest, torch.ones_like(nearest)).clamp(min=EPS)
    if distance_scale == "local":  # in units of the scene's mean nearest-neighbour distance
        typical = _masked_mean(torch.where(has, nearest, torch.zeros_like(nearest)), has.float())
        unit_d = mean_d / typical.clamp(min=EPS)[:, None]
    elif distance_scale == "pair":  # in units of each end's own nearest-neighbour distance
        unit_d = mean_d / (nearest[:, iu] * nearest[:, ju]).sqrt()
    else:
        unit_d = mean_d
    return unit_d.clamp(min=EPS).log()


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


def _gate(layer: nn.Module, hidden: int, aggregation: str) -> None:
    """The aggregation of a layer, with its per-edge gate `select` where it is "gated" (made
    first, so a seed initialises every layer's weights as before)."""
    layer.aggregation = aggregation
    if aggregation == "gated":
        layer.select = nn.Linear(hidden, 1)


class MessageLayer(nn.Module):
    """Edge -> node (gated sum or mean, and max) -> edge, symmetric in the edge's two ends.

    `gated` sums the edges of a node weighted by a learned gate in [0, 1] per edge, so a node
    counts its rigid or near partners whatever the number of keypoints in the scene (a mean
    would dilute them as K grows); `mean` is the masked mean."""

    def __init__(self, hidden: int, dropout: float, aggregation: str = "gated"):
        super().__init__()
        _gate(self, hidden, aggregation)
        if aggregation == "gated":
            self.value = nn.Linear(hidden, hidden)
        self.node = _mlp(2 * hidden, hidden, hidden, dropout)
        self.edge = _mlp(3 * hidden, hidden, hidden, dropout)
        self.norm = nn.LayerNorm(hidden)

    def forward(self, e: torch.Tensor, ordered: torch.Tensor) -> torch.Tensor:
        # e: [B, K, K, H]; ordered: [B, K, K] (valid i != j, structure_learning.pairs)
        m = ordered[..., None].float()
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

    def on_edges(self, e, ends, node, edge, n_nodes: int) -> torch.Tensor:
        """`forward` on an edge list: e [P, H] of the unordered pairs ends [P, 2]; node, edge
        [G]: keypoint node[g] gathers from pair edge[g]; n_nodes keypoints -> [P, H]."""
        x = e[edge]  # [G, H]
        h = e.shape[-1]
        count = torch.zeros(n_nodes, 1, dtype=e.dtype, device=e.device)
        count.index_add_(0, node, torch.ones_like(x[:, :1]))
        total = torch.zeros(n_nodes, h, dtype=e.dtype, device=e.device)
        if self.aggregation == "gated":
            mean = total.index_add_(0, node, torch.sigmoid(self.select(x)) * self.value(x))
            mean = mean / SUM_SCALE
        else:
            mean = total.index_add_(0, node, x) / count.clamp(min=1.0)
        low = torch.finfo(e.dtype).min
        top = torch.full_like(total, low).scatter_reduce_(0, node[:, None].expand(-1, h), x, "amax")
        top = torch.where(count > 0, top, torch.zeros_like(top))
        n = self.node(torch.cat([mean, top], -1))  # [K, H]
        ni, nj = n[ends[:, 0]], n[ends[:, 1]]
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
        _gate(self, hidden, aggregation)
        self.proj = nn.Linear(hidden, hidden)
        self.gate = nn.Linear(1, hidden)
        self.edge = _mlp(2 * hidden, hidden, hidden, dropout)
        self.norm = nn.LayerNorm(hidden)

    def forward(self, e: torch.Tensor, ordered: torch.Tensor, excess: torch.Tensor, near=None):
        # e: [B, K, K, H]; ordered: [B, K, K]; excess: [B, K, K, K] indexed (i, j, k);
        # near: None (every third keypoint) or (index, excess, valid), each [B, K, K, M]: the M
        # third keypoints of each pair with the smallest excess (see `nearest_thirds`)
        m = ordered.float()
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

    def on_edges(self, e, side_i, side_j, excess, valid) -> torch.Tensor:
        """`forward` with `near` on an edge list: e [P, H]; side_i, side_j [P, M]: the pairs
        (i, k) and (j, k) of the M third keypoints k of each pair (i, j); excess (clamped at
        10) and valid [P, M] -> [P, H]."""
        a = self.proj(e)
        if self.aggregation == "gated":
            a = a * torch.sigmoid(self.select(e))
        g = torch.sigmoid(self.gate(excess[..., None])) * valid[..., None]
        t = (a[side_i] * a[side_j] * g).sum(1)
        if self.aggregation == "gated":
            t = t / SUM_SCALE
        else:
            t = t / valid.sum(-1).clamp(min=1.0)[..., None]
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


def nearest_thirds(excess: torch.Tensor, ordered: torch.Tensor, m: int):
    """For every pair (i, j), the `m` third keypoints k with the smallest geometric excess (the
    ones nearest to lying between i and j): (index, excess clamped at 10, valid), each
    [B, K, K, m]. `excess` is unclamped, so exact ties (which would make the choice depend on
    the keypoint order) do not happen in practice."""
    w = ordered[:, :, None, :] & ordered.transpose(1, 2)[:, None, :, :]  # ik and kj valid
    big = torch.finfo(excess.dtype).max
    ranked = torch.where(w, excess, torch.full_like(excess, big))
    value, index = torch.topk(ranked, m, dim=-1, largest=False)
    valid = (value < big).to(excess.dtype)
    return index, torch.where(value < big, value.clamp(max=10.0), torch.zeros_like(value)), valid


def nearest_partners(distance: torch.Tensor, ordered: torch.Tensor, m: int) -> torch.Tensor:
    """[B, K, K] bool: j is among the `m` keypoints nearest to i (mean distance), i != j."""
    big = torch.finfo(distance.dtype).max
    ranked = torch.where(ordered, distance, torch.full_like(distance, big))
    value, index = torch.topk(ranked, m, dim=-1, largest=False)
    near = torch.zeros_like(ordered).scatter_(-1, index, value < big)
    return near & ordered


def triangle_excess(keypoints: torch.Tensor, mask: torch.Tensor) -> torch.Tensor:
    """(D_ik + D_kj - D_ij) / D_ij of the mean pair distances D: [B, K, K, K] as (i, j, k)."""
    return excess_of(pair_geometry(keypoints, mask)[1])


def excess_of(dm: torch.Tensor, clamp: bool = True) -> torch.Tensor:
    """The geometric excess [B, K, K, K] (i, j, k) from mean pair distances dm [B, K, K]
    (clamped at 10 for the gates; unclamped for ranking, where the clamp would make ties)."""
    excess = dm[:, :, None, :] + dm.transpose(1, 2)[:, None, :, :] - dm[..., None]
    excess = excess / dm[..., None].clamp(min=EPS)
    return excess.clamp(max=10.0) if clamp else excess


class _EdgeGraph:
    """Index structure of an edge list: pairs [P, 2] (i < j, sorted, unique) of K keypoints."""

    def __init__(self, pairs: np.ndarray, k: int):
        p = len(pairs)
        src = np.concatenate([pairs[:, 0], pairs[:, 1]])
        dst = np.concatenate([pairs[:, 1], pairs[:, 0]])
        pid = np.concatenate([np.arange(p), np.arange(p)])
        order = np.lexsort((dst, src))
        src, dst, pid = src[order], dst[order], pid[order]
        self.key = src * k + dst  # sorted: (keypoint, partner) -> pair pid
        self.pid = pid
        start = np.searchsorted(src, np.arange(k))
        slot = np.arange(2 * p) - start[src]
        width = int(slot.max()) + 1 if p else 0
        self.partner = np.full((k, width), -1, dtype=np.int64)  # [K, D] partners, -1 = none
        self.partner_pair = np.zeros((k, width), dtype=np.int64)  # [K, D] their pair index
        self.partner[src, slot] = dst
        self.partner_pair[src, slot] = pid
        self.pairs = pairs
        self.k = k

    def nearest_partners(self, d: torch.Tensor, m: int) -> tuple[torch.Tensor, torch.Tensor]:
        """(node [G], pair [G]): each keypoint's m nearest partners (mean distances d [P])."""
        dev = d.device
        partner = torch.from_numpy(self.partner).to(dev)
        pair = torch.from_numpy(self.partner_pair).to(dev)
        big = torch.finfo(d.dtype).max
        ranked = torch.where(partner >= 0, d[pair], torch.full_like(d[pair], big))
        value, pos = torch.topk(ranked, min(m, ranked.shape[1]), dim=1, largest=False)
        keep = value < big
        node = torch.arange(self.k, device=dev)[:, None].expand_as(pos)
        return node[keep], pair.gather(1, pos)[keep]

    def nearest_thirds(self, d: torch.Tensor, m: int):
        """For every pair (i, j), the m third keypoints k with the smallest geometric excess
        among those with (i, k) and (j, k) both in the list: (pair of (i, k), pair of (j, k),
        excess clamped at 10, valid), each [P, m], as `nearest_thirds` of the dense path."""
        dev = d.device
        i, j = self.pairs[:, 0], self.pairs[:, 1]
        third = self.partner[i]  # [P, D] partners of i
        side_i = self.partner_pair[i]
        want = j[:, None] * self.k + third
        pos = np.searchsorted(self.key, want).clip(max=len(self.key) - 1)
        ok = (third >= 0) & (third != j[:, None]) & (self.key[pos] == want)
        side_j = np.where(ok, self.pid[pos], 0)
        side_i = torch.from_numpy(np.where(ok, side_i, 0)).to(dev)
        side_j = torch.from_numpy(side_j).to(dev)
        ok = torch.from_numpy(ok).to(dev)
        dp = d[:, None]
        excess = (d[side_i] + d[side_j] - dp) / dp.clamp(min=EPS)
        big = torch.finfo(d.dtype).max
        ranked = torch.where(ok, excess, torch.full_like(excess, big))
        value, pos = torch.topk(ranked, min(m, ranked.shape[1]), dim=1, largest=False)
        valid = value < big
        value = torch.where(valid, value.clamp(max=10.0), torch.zeros_like(value))
        return side_i.gather(1, pos), side_j.gather(1, pos), value, valid


class Relational(nn.Module):
    """Pair evidence -> edge embeddings -> message and triangle layers -> one logit per pair
    (the module docstring tells the whole story; `edge_logits` is the sparse path of large
    scenes)."""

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
        # inference settings, not weights: scenes of at least `sparse_from` keypoints run on
        # the candidate edges of each keypoint's `candidates` nearest partners (None: never)
        self.sparse_from = SPARSE_FROM
        self.candidates = CANDIDATES
        single = replace(config, projected=False, spatial=False)
        self.projected = Relational(single) if config.projected else None
        self.spatial = Relational(single) if config.spatial else None

    def uses_edge_list(self, k: int) -> bool:
        """Whether a scene of k keypoint slots goes through `edge_logits` (in eval mode, from
        `sparse_from` keypoints on, for a configuration with both neighbour limits)."""
        c = self.config
        return (
            not self.training
            and self.sparse_from is not None
            and k >= self.sparse_from
            and c.triangle_neighbours > 0
            and 0 < c.node_neighbours <= self.candidates
        )

    def forward(self, keypoints: torch.Tensor, mask: torch.Tensor) -> torch.Tensor:
        # keypoints: [B, K, T, D] raw positions, D = 2 or 3 (NaN = missing); mask: [B, K]
        # -> logits [B, K, K]
        if (self.projected is not None or self.spatial is not None) and self.training:
            raise RuntimeError(
                "a model with projected=true or spatial=true is joined from trained files "
                "(structure-learning join), not trained"
            )
        if self.spatial is not None and keypoints.shape[-1] == 3:
            flat = out_of_plane(keypoints, mask) < FLAT_BELOW
            return self._gated_forward(keypoints, mask, self.spatial, flat)
        if self.config.view == "rectify" and keypoints.shape[-1] == 2 and not self.training:
            keypoints = rectify_plane(keypoints, mask)
            if self.projected is not None:
                return self._gated_forward(keypoints, mask, self.projected)
        return self._plain_forward(keypoints, mask)

    def _plain_forward(self, keypoints: torch.Tensor, mask: torch.Tensor) -> torch.Tensor:
        if self.uses_edge_list(keypoints.shape[1]):
            return self._sparse_forward(keypoints, mask)
        return self.dense_forward(keypoints, mask)

    def _gated_forward(
        self, keypoints: torch.Tensor, mask: torch.Tensor, other: Relational, flat=None
    ) -> torch.Tensor:
        """Scenes without a rigid part (`views.planar_excess` above `views.PROJECTED_FROM`)
        through `other`'s weights: `projected` for rectified 2-D scenes, `spatial` for 3-D
        ones. A 3-D scene keeps the first weights only where it is `flat` [B] too (a planar
        mechanism seen in 3-D); a 2-D scene with a rigid part (`flat` None) gets the mean of
        both sets' logits, never `SURE_MARGIN` below the first's own, but crowded scenes (the
        edge list's, `uses_edge_list`) keep the first set's alone: the cost of one network."""
        far = planar_excess(keypoints, mask) > PROJECTED_FROM
        if flat is not None:
            far = far | ~flat.to(far.device)
        other.sparse_from, other.candidates = self.sparse_from, self.candidates
        if far.all():
            return other._plain_forward(keypoints, mask)
        near = ~far
        if flat is None and not self.uses_edge_list(keypoints.shape[1]):
            geometry = self.dense_geometry(keypoints[near], mask[near])  # computed once
            own = self.dense_network(geometry)
            first = torch.maximum(0.5 * (own + other.dense_network(geometry)), own - SURE_MARGIN)
        else:
            first = self._plain_forward(keypoints[near], mask[near])
        if near.all():
            return first
        out = keypoints.new_empty(mask.shape + mask.shape[-1:])
        out[near] = first.to(out.dtype)
        out[far] = other._plain_forward(keypoints[far], mask[far]).to(out.dtype)
        return out

    def _sparse_forward(self, keypoints: torch.Tensor, mask: torch.Tensor) -> torch.Tensor:
        """`edge_logits` of each episode, in the layout of `dense_forward`: NOT_LINKED off the
        candidate edges."""
        b, k = keypoints.shape[:2]
        dtype = keypoints.dtype if keypoints.dtype.is_floating_point else torch.float32
        out = torch.full((b, k, k), NOT_LINKED, dtype=dtype, device=keypoints.device)
        for n in range(b):
            idx = mask[n].nonzero().squeeze(1)
            if len(idx) < 2:
                continue
            pairs, logits = self.edge_logits(keypoints[n, idx])
            i, j = idx[pairs[:, 0]], idx[pairs[:, 1]]
            out[n, i, j] = logits.to(dtype)
            out[n, j, i] = logits.to(dtype)
        return out

    def edge_logits(self, keypoints: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """The logits of one scene's candidate edges, without any [K, K] tensor.

        keypoints: [K, T, D] raw positions (NaN = missing, every keypoint seen at least once)
        -> (pairs [P, 2] long, i < j: the unordered pairs where one end is among the
        `candidates` nearest keypoints of the other by mean distance; logits [P]).

        The same weights and the same operations as `dense_forward`, on an edge list: a
        keypoint gathers from its `node_neighbours` nearest partners (all among its
        candidates), and the third keypoints of a pair are ranked among those whose two
        sides are candidate edges, so a pair whose dense third keypoints all qualify gets
        the dense logit up to float rounding. Every other pair is not linked."""
        c = self.config
        dev = keypoints.device
        k = keypoints.shape[0]
        x, w = normalised_scene(keypoints[None], torch.ones(1, k, dtype=torch.bool, device=dev))
        pairs = candidate_pairs(x[0].cpu().numpy(), w[0].cpu().numpy() > 0, self.candidates)
        graph = _EdgeGraph(pairs, k)
        iu, ju = (torch.from_numpy(v).to(dev) for v in pairs.T)
        mean_d, rest = pair_statistics(
            x, w, iu, ju, c.spectral_bands, c.spectral_spacing, c.prediction_lags
        )
        big = torch.finfo(mean_d.dtype).max
        nearest = torch.full((1, k), big, dtype=mean_d.dtype, device=dev)
        nearest = nearest.scatter_reduce(1, iu[None], mean_d, "amin")
        nearest = nearest.scatter_reduce(1, ju[None], mean_d, "amin")
        unit = unit_log_distance(mean_d, c.distance_scale, nearest, nearest < big, iu, ju)
        evidence = torch.cat([unit[..., None], rest], -1)[0].to(keypoints.dtype)
        e = self.embed(evidence / FEATURE_SCALE)  # [P, H]
        d = mean_d[0]
        node, edge = graph.nearest_partners(d, c.node_neighbours)
        side_i, side_j, excess, valid = graph.nearest_thirds(d, c.triangle_neighbours)
        excess, valid = excess.to(e.dtype), valid.to(e.dtype)
        ends = torch.stack([iu, ju], 1)
        for layer, triangle in zip(self.layers, self.triangles):
            e = triangle.on_edges(
                layer.on_edges(e, ends, node, edge, k), side_i, side_j, excess, valid
            )
        return ends, self.out(e).squeeze(-1)

    def dense_forward(self, keypoints: torch.Tensor, mask: torch.Tensor) -> torch.Tensor:
        """Every pair at once, as trained: [B, K, K, H] edges, [B, K, K, K] triangles."""
        return self.dense_network(self.dense_geometry(keypoints, mask))

    def dense_geometry(self, keypoints: torch.Tensor, mask: torch.Tensor) -> tuple:
        """What `dense_network` reads, which has no weights: the pair evidence, the ordered
        pairs, the triangles' excess and nearest thirds, the partners each keypoint gathers
        from (the same for every set of weights of one configuration)."""
        k = keypoints.shape[1]
        ordered = ordered_pair_mask(mask)
        evidence, distance = pair_geometry(
            keypoints,
            mask,
            self.config.spectral_bands,
            self.config.distance_scale,
            self.config.spectral_spacing,
            self.config.prediction_lags,
        )
        excess = excess_of(distance, clamp=False)
        m = self.config.triangle_neighbours
        near = nearest_thirds(excess, ordered, m) if 0 < m < k - 2 else None
        excess = excess.clamp(max=10.0).to(evidence.dtype)
        m = self.config.node_neighbours
        gather = nearest_partners(distance, ordered, m) if 0 < m < k - 1 else ordered
        return evidence, ordered, excess, near, gather

    def dense_network(self, geometry: tuple) -> torch.Tensor:
        """The link logits [B, K, K] of `dense_geometry`'s output, through these weights."""
        evidence, ordered, excess, near, gather = geometry
        e = self.embed(evidence / FEATURE_SCALE)
        excess = excess.to(e.dtype)
        for layer, triangle in zip(self.layers, self.triangles):
            e = triangle(layer(e, gather), ordered, excess, near)
        logits = self.out(e).squeeze(-1)
        return 0.5 * (logits + logits.transpose(1, 2))
