"""Undo a camera's view of a planar scene: the plane's metric, found from the links themselves.

A camera that films a planar mechanism maps the plane of motion onto the image by one fixed map:
an affine map for an orthographic camera (a tilted view squeezes one direction), a homography
with perspective. Link lengths are not kept in the image, but the map is the same for every
link of the scene and every frame. So there is a rectifying map R (image -> plane, up to a
similarity) under which the links are rigid again, and it can be found by asking for exactly
that: among the pairs of near keypoints, the most rigid ones become as rigid as they can be.

    R(x) = S x / (1 + p . x),   S = expm([[a, b], [b, -a]])  (symmetric, det 1),  p in R^2

theta = (a, b, p1, p2): (a, b) the shape of the affine part (every view of the plane up to a
similarity; the identity at 0), p the projective part (the horizon). Per scene, `search`
minimises the mean of log(var_t log d_ij(t) + eps) over the most rigid quarter of the pairs of
each keypoint with its nearest partners, plus a small pull towards the identity. It starts from
the identity, a grid of tilted views and the ellipses that single pairs' image vectors trace
(through an affine view a rigid link's vector stays on one centred ellipse, whose shape is the
view's), adds tilts of the horizon to the best of these, and refines the best two by
Gauss-Newton steps on the rigid pairs' log lengths (derivatives in closed form, every scene of
a batch at once, no autograd; each candidate map is evaluated on the K keypoints, an affine one
as a single matrix product on the pairs' image vectors). A frontal view stays as it is, since
the identity already makes the links rigid; a scene whose links barely turn gives the search no
preference, and the pull keeps it at the identity. Under noise the best map of a frontal scene fits some of the noise, so a map is used only where it gains MARGIN
nats of the objective over the identity, or makes the rigid pairs rigid to the floor.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import torch

EPS_VAR = 1e-6  # floor of var(log d): a CV of 1e-3, below what any tracker resolves
PULL = 0.5  # weight of |theta|^2: the identity wins unless the links say otherwise
NEAREST = 4  # partners per keypoint whose pairs enter the objective
FRAMES = 32  # frames (evenly spaced) the search reads
TRIM = 0.25  # share of the pairs, the most rigid ones, that the objective averages
MIN_DENOM = 0.4  # 1 + p . x stays above this on every seen point (the horizon off the scene)
CONICS = 8  # starts from the pairs whose vectors fit one ellipse best
REFINED = 2  # starts refined side by side
NEWTON = 10  # Gauss-Newton steps
MARGIN = 0.25  # nats of the objective a map must gain over the identity to be used
BLOCK = 2**18  # numbers per temporary of the candidates' evaluation (2 MiB in float64)
RIGID = 1.001  # a scene whose rigid quarter has var(log d) below (RIGID - 1) * EPS_VAR stays


def rectify_plane(keypoints: torch.Tensor, mask: torch.Tensor) -> torch.Tensor:
    """keypoints [B, K, T, 2] (NaN where missing), mask [B, K] -> the same positions through
    each scene's rectifying map, centred and scaled to unit RMS spread (NaN kept)."""
    with torch.no_grad():
        x, seen = normalised(keypoints, mask)
        theta = search(x, seen, mask)
        y = apply(theta[:, None], x[:, None])[:, 0]
        y = torch.where(seen[..., None], y, torch.full_like(y, math.nan))
        return y.to(keypoints.dtype)


def normalised(keypoints: torch.Tensor, mask: torch.Tensor):
    """(positions centred and scaled to unit RMS spread, float64, zero where unseen; seen
    [B, K, T])."""
    x = keypoints.double()
    seen = torch.isfinite(x).all(-1) & mask[:, :, None]
    x = torch.where(seen[..., None], x, torch.zeros_like(x))
    w = seen.double()
    count = w.sum((1, 2)).clamp(min=1.0)
    centre = (x * w[..., None]).sum((1, 2)) / count[:, None]
    x = (x - centre[:, None, None]) * w[..., None]
    spread = ((x**2).sum(-1) * w).sum((1, 2)) / count
    return x / spread.clamp(min=1e-12).sqrt()[:, None, None, None], seen


def apply(theta: torch.Tensor, x: torch.Tensor) -> torch.Tensor:
    """theta [..., 4], x [..., N, T, 2] (theta broadcast over N and T) -> R(x) [..., N, T, 2]."""
    a, b = theta[..., 0], theta[..., 1]
    r = (a**2 + b**2).sqrt()
    c = torch.cosh(r)
    s = torch.where(r > 1e-12, torch.sinh(r) / r.clamp(min=1e-12), torch.ones_like(r))
    e = (..., None, None)
    s11, s12, s22 = (c + s * a)[e], (s * b)[e], (c - s * a)[e]
    p1, p2 = theta[..., 2][e], theta[..., 3][e]
    x0, x1 = x[..., 0], x[..., 1]
    denom = 1.0 + p1 * x0 + p2 * x1
    return torch.stack([s11 * x0 + s12 * x1, s12 * x0 + s22 * x1], -1) / denom[..., None]


def near_pairs(x: torch.Tensor, seen: torch.Tensor, mask: torch.Tensor, m: int = NEAREST):
    """The unordered pairs of each keypoint with its m nearest partners (distance of mean
    positions): (i, j) [B, P] indices and valid [B, P] (P the most any scene has)."""
    b, k = mask.shape
    w = seen.to(x.dtype)
    mean = (x * w[..., None]).sum(2) / w.sum(2).clamp(min=1.0)[..., None]  # [B, K, 2]
    d = torch.cdist(mean, mean)
    eye = torch.eye(k, dtype=torch.bool, device=x.device)
    valid = mask[:, :, None] & mask[:, None, :] & ~eye
    d = torch.where(valid, d, torch.full_like(d, math.inf))
    value, index = torch.topk(d, min(m, k - 1), dim=-1, largest=False)
    near = torch.zeros_like(valid).scatter_(-1, index, torch.isfinite(value)) & valid
    near = (near | near.transpose(1, 2)).triu(1)
    count = near.flatten(1).sum(-1)
    p = max(int(count.max()), 1)
    # each scene's pairs first (stable order), padding after
    flat = near.flatten(1)
    order = torch.argsort((~flat).to(torch.int8), dim=1, stable=True)[:, :p]
    ok = torch.gather(flat, 1, order)
    return order // k, order % k, ok


class Ends(NamedTuple):
    """The search's view of a batch (`pair_ends`): the pairs, the frames where both ends are
    seen, and the keypoints one coordinate per tensor (a candidate map is evaluated component
    by component, on the K keypoints, and only then taken to the pairs)."""

    i: torch.Tensor  # [B, P] first end (index into K)
    j: torch.Tensor  # [B, P] second end
    w: torch.Tensor  # [B, P, T] 1.0 where both ends are seen (and the pair is one), else 0.0
    n: torch.Tensor  # [B, P] frames with both ends seen, at least 1
    enough: torch.Tensor  # [B, P] bool: at least 3 frames seen
    quad: torch.Tensor  # [B, 3, P * T] u0^2, 2 u0 u1, u1^2 of the image vector u = x_i - x_j
    x0: torch.Tensor  # [B, K, 1, T] the keypoints' coordinates in the frames read (0 unseen)
    x1: torch.Tensor
    seen: torch.Tensor  # [B, K, 1, T]

    def take(self, index: torch.Tensor) -> Ends:
        """The ends of the scenes `index` (a subset, or scenes repeated)."""
        return Ends(*(z[index] for z in self))


def pair_ends(x: torch.Tensor, seen: torch.Tensor, pairs) -> Ends:
    """The search's view of a batch: pairs (i, j, valid) from `near_pairs`, x [B, K, T, 2] and
    seen [B, K, T] the frames read."""
    i, j, ok = pairs
    rows = torch.arange(x.shape[0], device=x.device)[:, None]
    w = (seen[rows, i] & seen[rows, j] & ok[..., None]).to(x.dtype)
    count = w.sum(-1)
    u = x[rows, i] - x[rows, j]  # [B, P, T, 2]
    quad = torch.stack([u[..., 0] ** 2, 2 * u[..., 0] * u[..., 1], u[..., 1] ** 2], 1)
    x0, x1 = x[:, :, None, :, 0].contiguous(), x[:, :, None, :, 1].contiguous()
    return Ends(
        i, j, w, count.clamp(min=1.0), count >= 3, quad.flatten(2), x0, x1, seen[:, :, None]
    )


def at_pairs(z: torch.Tensor, e: Ends, i=None, j=None) -> torch.Tensor:
    """z [B, K, ...] -> z_i - z_j [B, P, ...] for the pairs (i, j) [B, P] (default: e's)."""
    i = e.i if i is None else i
    j = e.j if j is None else j
    b, k = z.shape[:2]
    flat = z.reshape(b * k, -1)
    base = (torch.arange(b, device=z.device) * k)[:, None]
    zi = flat.index_select(0, (base + i).flatten())
    zj = flat.index_select(0, (base + j).flatten())
    return (zi - zj).view(b, i.shape[1], *z.shape[2:])


def _shape(theta: torch.Tensor):
    """S = expm([[a, b], [b, -a]]) of theta [..., 4]: (s11, s12, s22, r, sinh(r) / r)."""
    a, b = theta[..., 0], theta[..., 1]
    r = (a**2 + b**2).sqrt()
    c = torch.cosh(r)
    s = torch.where(r > 1e-12, torch.sinh(r) / r.clamp(min=1e-12), torch.ones_like(r))
    return c + s * a, s * b, c - s * a, r, s


def metric(theta: torch.Tensor):
    """M = S^T S (= S^2) of theta [..., 4]: (m11, m12, m22), each [...]; the squared length of
    R(x_i) - R(x_j) is u^T M u, u = x_i / (1 + p . x_i) - x_j / (1 + p . x_j)."""
    s11, s12, s22 = _shape(theta)[:3]
    return s11 * s11 + s12 * s12, s12 * (s11 + s22), s12 * s12 + s22 * s22


def _affine(theta: torch.Tensor) -> bool:
    return not bool(theta[..., 2:].any())


def _keypoint_map(theta: torch.Tensor, e: Ends):
    """R(x) of every keypoint under each candidate theta [B, C, 4]: (z0, z1, y0, y1, denom),
    each [B, K, C, T]; y = x / (1 + p . x), z = S y."""
    p1, p2 = theta[:, None, :, 2, None], theta[:, None, :, 3, None]  # [B, 1, C, 1]
    s11, s12, s22 = (m[:, None, :, None] for m in _shape(theta)[:3])
    denom = 1.0 + p1 * e.x0 + p2 * e.x1
    y0, y1 = e.x0 / denom, e.x1 / denom
    return s11 * y0 + s12 * y1, s12 * y0 + s22 * y1, y0, y1, denom


def _horizon(denom: torch.Tensor, e: Ends) -> torch.Tensor:
    """denom [B, K, C, T] -> [B, C]: 1 + p . x >= MIN_DENOM at every seen point."""
    low = torch.where(e.seen, denom, math.inf).amin(3).amin(1)
    return low >= MIN_DENOM


def _variance(logd: torch.Tensor, w: torch.Tensor, n: torch.Tensor) -> torch.Tensor:
    """The variance over the last axis (frames) where w is 1: logd [..., T] -> [...]."""
    mean = (logd * w).sum(-1) / n
    centred = (logd - mean[..., None]) * w
    return (centred * centred).sum(-1) / n


def pair_scores(theta: torch.Tensor, e: Ends, horizon: bool = False):
    """log(var_t log d + eps) of every pair under each candidate: theta [B, C, 4] -> [B, C, P]
    (inf where a pair has fewer than 3 frames seen); with horizon, also `_horizon` [B, C].
    Affine candidates (p = 0) are one small matrix product on the image vectors' squares.
    The candidates go in blocks of at most BLOCK numbers per temporary (fresh large buffers
    cost the allocator more than the arithmetic)."""
    b, c = theta.shape[:2]
    p, t = e.w.shape[1:]
    per = b * p * t * (1 if _affine(theta) else 2)
    step = max(1, BLOCK // max(per, 1))
    if step >= c:
        score, ok = _pair_scores(theta, e)
    else:
        parts = [_pair_scores(theta[:, k : k + step], e) for k in range(0, c, step)]
        score, ok = torch.cat([z[0] for z in parts], 1), torch.cat([z[1] for z in parts], 1)
    return (score, ok) if horizon else score


def _pair_scores(theta: torch.Tensor, e: Ends):
    b, c = theta.shape[:2]
    p, t = e.w.shape[1:]
    if _affine(theta):
        d2 = torch.bmm(torch.stack(metric(theta), -1), e.quad).view(b, c, p, t)
        var = _variance(0.5 * (d2 + 1e-24).log(), e.w[:, None], e.n[:, None])  # [B, C, P]
        ok = torch.ones(b, c, dtype=torch.bool, device=theta.device)
    else:
        z0, z1, _, _, denom = _keypoint_map(theta, e)
        v = at_pairs(torch.stack([z0, z1], 2), e)  # [B, P, 2, C, T]
        d2 = v[:, :, 0] ** 2 + v[:, :, 1] ** 2
        var = _variance(0.5 * (d2 + 1e-24).log(), e.w[:, :, None], e.n[..., None]).transpose(1, 2)
        ok = _horizon(denom, e)
    score = torch.where(e.enough[:, None], (var + EPS_VAR).log(), math.inf)
    return score, ok


def trimmed(score: torch.Tensor) -> torch.Tensor:
    """[..., P] pair scores -> [...]: the mean of the lowest quarter of the finite ones (nan
    where none is)."""
    count = torch.isfinite(score).sum(-1)
    q = (count.to(score.dtype) * TRIM).ceil().clamp(min=1)
    top = torch.sort(score, -1).values  # ascending, inf last
    rank = torch.arange(top.shape[-1], device=score.device)
    j = torch.where(rank < q[..., None], top, torch.zeros_like(top)).sum(-1) / q
    return torch.where(count > 0, j, math.nan)


def objective(theta: torch.Tensor, e: Ends) -> torch.Tensor:
    """theta [B, C, 4] -> [B, C]: the mean score of the most rigid quarter of the pairs, plus
    the pull; inf where the horizon crosses the scene. e: `pair_ends`."""
    score, ok = pair_scores(theta, e, horizon=True)
    j = trimmed(score) + PULL * theta.pow(2).sum(-1)
    return torch.where(ok & torch.isfinite(j), j, math.inf)


def _grid(rows: list[list[float]], like: torch.Tensor) -> torch.Tensor:
    return torch.tensor(rows, dtype=like.dtype, device=like.device)


def tilt_grid(like: torch.Tensor) -> torch.Tensor:
    """[C, 4]: the identity and affine views of several tilts and tilt directions."""
    rows = [[0.0, 0.0, 0.0, 0.0]]
    for r in (0.15, 0.35):  # about 30 and 50 degrees of tilt
        for n in range(6):
            phi = 2 * math.pi * n / 6
            rows.append([r * math.cos(phi), r * math.sin(phi), 0.0, 0.0])
    return _grid(rows, like)


def horizon_grid(like: torch.Tensor) -> torch.Tensor:
    """[C, 4]: projective parts p of two strengths in six directions."""
    rows = []
    for r in (0.05, 0.15):
        for n in range(6):
            phi = 2 * math.pi * n / 6
            rows.append([0.0, 0.0, r * math.cos(phi), r * math.sin(phi)])
    return _grid(rows, like)


def conic_starts(e: Ends, n: int = CONICS) -> torch.Tensor:
    """[B, n, 4]: the affine views that the pairs fitting one centred ellipse best ask for.

    Through an affine view a rigid link's vector v(t) stays on v^T M v = L^2, M = S^T S for the
    rectifying S, so S = M^(1/2) / det(M)^(1/4) of the least-squares conic through v(t). Pairs
    that barely turn fit any ellipse and are left out."""
    v = at_pairs(torch.stack([e.x0[:, :, 0], e.x1[:, :, 0]], -1), e)  # [B, P, T, 2]
    wd = e.w
    frames = wd.sum(-1)
    scale = ((v.pow(2).sum(-1) * wd).sum(-1) / frames.clamp(min=1.0)).clamp(min=1e-12)
    v = v / scale.sqrt()[..., None, None]
    d = torch.stack([v[..., 0] ** 2, 2 * v[..., 0] * v[..., 1], v[..., 1] ** 2], -1)
    eye3 = torch.eye(3, dtype=v.dtype, device=v.device)
    g = torch.einsum("bpti,bptj,bpt->bpij", d, d, wd) + 1e-9 * eye3
    h = torch.einsum("bpti,bpt->bpi", d, wd)
    coef = torch.linalg.solve(g, h[..., None])[..., 0]  # [B, P, 3]
    resid = ((d @ coef[..., None])[..., 0] - 1.0) ** 2
    rms = ((resid * wd).sum(-1) / frames.clamp(min=1.0)).sqrt()
    conic = torch.stack([coef[..., :2], coef[..., 1:]], -2)  # [[m11, m12], [m12, m22]]
    evals, evecs = torch.linalg.eigh(conic)
    turns = torch.linalg.eigvalsh(g)[..., 0] > 1e-4 * frames
    ok = (evals[..., 0] > 1e-6 * evals[..., 1].abs()) & (frames >= 8) & turns
    # S has eigenvalues exp(+-r) along M's eigenvectors, r = (log l_big - log l_small) / 4
    r = 0.25 * (evals[..., 1].clamp(min=1e-12).log() - evals[..., 0].clamp(min=1e-12).log())
    big = evecs[..., :, 1]
    a = r * (big[..., 0] ** 2 - big[..., 1] ** 2)
    b = r * 2 * big[..., 0] * big[..., 1]
    theta = torch.stack([a, b, torch.zeros_like(a), torch.zeros_like(a)], -1)
    rms = torch.where(ok, rms, torch.full_like(rms, math.inf))
    n = min(n, rms.shape[1])
    value, pick = torch.topk(rms, n, dim=1, largest=False)
    theta = torch.gather(theta, 1, pick[..., None].expand(-1, -1, 4))
    return torch.where(torch.isfinite(value)[..., None], theta, torch.zeros_like(theta))


def pair_points(e: Ends, i: torch.Tensor, j: torch.Tensor):
    """The coordinates of the pairs' ends (i, j) [N, Q]: (xi0, xi1, xj0, xj1), each [N, Q, T]."""
    n, k = e.x0.shape[:2]
    flat = torch.stack([e.x0[:, :, 0], e.x1[:, :, 0]], 2).reshape(n * k, -1)  # [N K, 2 T]
    base = (torch.arange(n, device=i.device) * k)[:, None]
    xi = flat.index_select(0, (base + i).flatten()).view(n, i.shape[1], 2, -1)
    xj = flat.index_select(0, (base + j).flatten()).view(n, i.shape[1], 2, -1)
    return xi[:, :, 0], xi[:, :, 1], xj[:, :, 0], xj[:, :, 1]


def centred_logs(theta: torch.Tensor, points, w: torch.Tensor):
    """The residuals of `refine` at theta [N, 4] on pairs whose ends are `points`
    (`pair_points`), frames w [N, Q, T]: (log d_ij(t) minus its mean over the frames seen, 0
    where unseen [N, Q, T]; var [N, Q]; their derivatives in theta [N, 4, Q, T], in closed
    form)."""
    xi0, xi1, xj0, xj1 = points
    col = (slice(None), None, None)  # [N] -> [N, 1, 1]
    a, b, p1, p2 = (theta[(*col, c)] for c in range(4))
    ri = 1.0 / (1.0 + p1 * xi0 + p2 * xi1)
    rj = 1.0 / (1.0 + p1 * xj0 + p2 * xj1)
    yi0, yi1, yj0, yj1 = xi0 * ri, xi1 * ri, xj0 * rj, xj1 * rj  # y = x / (1 + p . x)
    u0, u1 = yi0 - yj0, yi1 - yj1  # R(x_i) - R(x_j) = S u
    m11, m12, m22 = (m[col] for m in metric(theta))
    g0, g1 = m11 * u0 + m12 * u1, m12 * u0 + m22 * u1  # M u, M = S^2
    inv = 1.0 / (u0 * g0 + u1 * g1 + 1e-24)
    logd = -0.5 * inv.log()
    # p: du/dp_k = -(y_i y_ik - y_j y_jk), d log d = (M u . du) / d^2
    dp1 = -(g0 * (yi0 * yi0 - yj0 * yj0) + g1 * (yi1 * yi0 - yj1 * yj0)) * inv
    dp2 = -(g0 * (yi0 * yi1 - yj0 * yj1) + g1 * (yi1 * yi1 - yj1 * yj1)) * inv
    # (a, b): M = cosh(2r) I + f A, A = [[a, b], [b, -a]], f = sinh(2r) / r, h = f'(r) / r
    r = (theta[:, 0] ** 2 + theta[:, 1] ** 2).sqrt()
    small = r < 1e-3
    rs = torch.where(small, torch.ones_like(r), r)
    f = torch.where(small, 2.0 + (4.0 / 3.0) * r**2, torch.sinh(2 * rs) / rs)
    h = torch.where(
        small,
        8.0 / 3.0 + (16.0 / 15.0) * r**2,
        (2 * rs * torch.cosh(2 * rs) - torch.sinh(2 * rs)) / rs**3,
    )
    f, h = f[col], h[col]
    qi, qd, qo = u0 * u0 + u1 * u1, u0 * u0 - u1 * u1, 2 * u0 * u1
    qa = a * qd + b * qo  # u^T A u
    da = (f * a * qi + 0.5 * h * a * qa + 0.5 * f * qd) * inv
    db = (f * b * qi + 0.5 * h * b * qa + 0.5 * f * qo) * inv
    stacked = torch.stack([logd, da, db, dp1, dp2], 2)  # [N, Q, 5, T]
    n = w.sum(-1).clamp(min=1.0)
    wd = w[:, :, None]
    mean = (stacked * wd).sum(-1) / n[..., None]
    centred = (stacked - mean[..., None]) * wd
    var = centred[:, :, 0].pow(2).sum(-1) / n
    return centred[:, :, 0], var, centred[:, :, 1:].transpose(1, 2)


def refine(theta: torch.Tensor, e: Ends) -> tuple[torch.Tensor, torch.Tensor]:
    """Gauss-Newton steps (Levenberg-Marquardt damped, iteratively reweighted) from theta
    [N, 4] on the pairs most rigid at the start: each pair's centred log-lengths are the
    residuals, weighted by 1 / (var + eps), so a step has the gradient of the objective and
    converges fast where the links are exactly rigid; a step is taken where it lowers the full
    objective. The residuals' derivatives are exact (the map's, in closed form), only the
    chosen pairs are taken, and a row stops where a step gains less than 1e-3 nats or where its
    damping has grown past 1 (steps kept failing). -> (theta [N, 4], objective [N])."""
    score = pair_scores(theta[:, None], e)[:, 0]
    count = torch.isfinite(score).sum(-1)
    q = (count.to(theta.dtype) * TRIM).ceil().clamp(min=1).long()
    kth = torch.sort(score, -1).values.gather(1, (q - 1)[:, None])
    chosen = (score <= kth) & torch.isfinite(score)  # [N, P]
    # the chosen pairs first (stable order), as few columns as the most any row has
    width = max(int(chosen.sum(-1).max()), 1)
    order = torch.argsort((~chosen).to(torch.int8), dim=1, stable=True)[:, :width]
    ci, cj = e.i.gather(1, order), e.j.gather(1, order)
    cw = e.w.gather(1, order[..., None].expand(-1, -1, e.w.shape[2]))
    picked = chosen.gather(1, order).to(theta.dtype)  # [N, Q]
    cw = cw * picked[..., None]
    frames = cw.sum(-1).clamp(min=1.0)
    points = pair_points(e, ci, cj)
    theta = theta.clone()
    best = objective(theta[:, None], e)[:, 0]
    eye = torch.eye(4, dtype=theta.dtype, device=theta.device)
    damping = torch.full_like(best, 1e-3)
    # a row stops where it is done, so its answer does not depend on the other rows: the rows
    # still running, and their share of everything (taken again when one stops)
    act = torch.isfinite(best).nonzero().squeeze(1)
    sub = None
    for _ in range(NEWTON):
        if len(act) == 0:
            break
        if sub is None:
            sub = (e.take(act), tuple(z[act] for z in points), cw[act], picked[act], frames[act])
        se, spoints, scw, spicked, sframes = sub
        th, bst, dmp = theta[act], best[act], damping[act]
        res, var, jac = centred_logs(th, spoints, scw)  # [N, Q, T], [N, Q], [N, 4, Q, T]
        weight = spicked / (var + EPS_VAR) / sframes / spicked.sum(-1, keepdim=True)
        jw = jac * weight[:, None, :, None]
        normal = torch.einsum("nipt,njpt->nij", jw, jac) + PULL * eye
        grad = torch.einsum("nipt,npt->ni", jw, res) + PULL * th
        damped = normal + dmp[:, None, None] * torch.diag_embed(normal.diagonal(0, 1, 2))
        ok = torch.isfinite(damped).flatten(1).all(-1) & torch.isfinite(grad).all(-1)
        damped = torch.where(ok[:, None, None], damped, eye.expand_as(damped))
        step = -torch.linalg.solve(damped, torch.where(ok[:, None], grad, 0.0)[..., None])[..., 0]
        cand = th + step.clamp(-0.3, 0.3)
        value = objective(cand[:, None], se)[:, 0]
        better = (value < bst - 1e-9) & ok
        theta[act] = torch.where(better[:, None], cand, th)
        gain = torch.where(better, bst - value, torch.zeros_like(bst))
        best[act] = torch.where(better, value, bst)
        dmp = torch.where(better, dmp / 10, dmp * 10).clamp(1e-9, 1e9)
        damping[act] = dmp
        # done where a step gains (almost) nothing, or where none has been found for a while
        stop = (better & (gain < 1e-3)) | (dmp > 1.0)
        if bool(stop.any()):
            act, sub = act[~stop], None
    return theta, best


def search_ends(x: torch.Tensor, seen: torch.Tensor, mask: torch.Tensor) -> Ends:
    """The pair ends the search reads (x from `normalised`): each keypoint's pairs with its
    nearest partners, on FRAMES evenly spaced frames."""
    t = x.shape[2]
    frames = torch.linspace(0, t - 1, min(t, FRAMES), device=x.device).round().long()
    return pair_ends(x[:, :, frames], seen[:, :, frames], near_pairs(x, seen, mask))


def search(x: torch.Tensor, seen: torch.Tensor, mask: torch.Tensor) -> torch.Tensor:
    """The rectifying theta [B, 4] of each scene (x from `normalised`)."""
    b, k = x.shape[:2]
    if k < 3:
        return x.new_zeros(b, 4)
    ends = search_ends(x, seen, mask)
    # scenes whose near pairs are already as rigid as the floor allows stay as they are
    plain = objective(x.new_zeros(b, 1, 4), ends)[:, 0]
    theta = x.new_zeros(b, 4)
    rest = (plain > math.log(RIGID * EPS_VAR)).nonzero().squeeze(1)
    if len(rest) == 0:
        return theta
    sub = ends.take(rest)
    found = _search(sub)
    # a view is undone only where it makes the links clearly more rigid: under noise a frontal
    # scene's best map fits the noise by a fraction of a nat, a real tilt gains several; a map
    # that makes the rigid pairs rigid to the floor is used whatever it gains (a small tilt)
    value = objective(found[:, None], sub)[:, 0]
    gain = plain[rest] - value
    use = (gain >= MARGIN) | (value <= math.log(2.0 * EPS_VAR))
    theta[rest] = torch.where(use[:, None], found, torch.zeros_like(found))
    return theta


def _search(ends: Ends) -> torch.Tensor:
    """search() on the pair ends of the scenes that need it."""
    b = ends.i.shape[0]
    x = ends.x0
    rows = torch.arange(b, device=x.device)
    starts = torch.cat([tilt_grid(x)[None].expand(b, -1, -1), conic_starts(ends)], 1)
    affine = starts[rows, objective(starts, ends).argmin(1)]  # [B, 4]
    # the horizon: tilts of the best affine start towards every direction; the best few of
    # these starts are refined side by side (a homography has local minima an affine view has not)
    starts = torch.cat([affine[:, None], affine[:, None] + horizon_grid(x)[None]], 1)
    n = min(REFINED, starts.shape[1])
    pick = torch.topk(objective(starts, ends), n, dim=1, largest=False).indices
    starts = torch.gather(starts, 1, pick[..., None].expand(-1, -1, 4)).reshape(b * n, 4)
    theta, value = refine(starts, ends.take(rows.repeat_interleave(n)))
    return theta.reshape(b, n, 4)[rows, value.reshape(b, n).argmin(1)]


#: a 2-D scene is taken for 3-D motion seen through one camera where, after `rectify_plane`, a
#: quarter of its keypoints have no near partner whose distance is rigid to within PROJECTED_FROM
#: standard errors of what the scene's own jitter gives a rigid pair (`planar_excess`): one view
#: of a plane makes every link of a planar mechanism rigid at once; 3-D motion leaves a few
#: pairs rigid by accident (a bone that stays parallel to the image), not a quarter of the body
PROJECTED_FROM = 3.0
PLANAR_SHARE = 0.25  # the share of keypoints whose most rigid near pair the cue reads
JITTER_FRAMES = 8  # fewer frames than this: no jitter estimate, the scene counts as planar


def jitter_variance(y: torch.Tensor, seen: torch.Tensor) -> torch.Tensor:
    """The variance of white noise on each coordinate of each scene, from its keypoints' fourth
    differences in time (a smooth motion's are far smaller; white noise gives 70 sigma^2):
    y [B, K, T, 2] (any values where not seen), seen [B, K, T] -> [B] (the median of the squared
    differences over 0.4549, the median of chi-squared with one degree of freedom)."""
    ok = seen[..., 4:] & seen[..., 3:-1] & seen[..., 2:-2] & seen[..., 1:-3] & seen[..., :-4]
    d4 = (
        y[..., 4:, :]
        - 4 * y[..., 3:-1, :]
        + 6 * y[..., 2:-2, :]
        - 4 * y[..., 1:-3, :]
        + y[..., :-4, :]
    )
    sq = torch.where(ok[..., None], d4 * d4, torch.full_like(d4, math.nan))
    out = torch.stack([torch.nanmedian(s.flatten()) for s in sq]) if len(sq) else sq.new_zeros(0)
    return torch.nan_to_num(out, nan=0.0) / (70.0 * 0.4549)


def planar_excess(y: torch.Tensor, mask: torch.Tensor) -> torch.Tensor:
    """How far each 2-D scene is from a planar mechanism, in standard errors of its own noise.

    y: [B, K, T, 2] positions (NaN where missing), after `rectify_plane`; mask [B, K] -> [B].
    For each pair of a keypoint with its NEAREST nearest partners, z = log(var_t log d /
    expected) / sqrt(2 / n), where expected = 2 sigma^2 / mean(d)^2 is what white noise of the
    scene's `jitter_variance` sigma^2 gives a rigid pair over its n frames, and sqrt(2 / n) the
    standard error of that log ratio; each keypoint takes its most rigid pair's z, and the scene
    the value at its PLANAR_SHARE quantile over keypoints (the lower quartile: a quarter of the
    keypoints have a pair at least as rigid). About 0 (or below) for a planar mechanism under
    any view, noisy or not: each of its links is rigid. Far above 0 for 3-D motion through one
    camera, where only pairs that happen to move parallel to the image stay rigid. -inf where
    the scene has too few keypoints or frames to tell (it then counts as planar)."""
    b, k, t = y.shape[:3]
    out = torch.full((b,), -math.inf, dtype=torch.float64, device=y.device)
    if k < 2 or t < JITTER_FRAMES:
        return out
    x = y.double()
    seen = torch.isfinite(x).all(-1) & mask[:, :, None]
    x = torch.where(seen[..., None], x, torch.zeros_like(x))
    sigma2 = jitter_variance(x, seen)
    i, j, ok = near_pairs(x, seen, mask)
    rows = torch.arange(b, device=y.device)[:, None]
    w = (seen[rows, i] & seen[rows, j] & ok[..., None]).double()  # [B, P, T]
    n = w.sum(-1)
    u = x[rows, i] - x[rows, j]
    d = (u * u).sum(-1).clamp(min=1e-300).sqrt()
    mean_d = (d * w).sum(-1) / n.clamp(min=1.0)
    var = _variance(d.clamp(min=1e-300).log(), w, n.clamp(min=1.0))
    expected = 2.0 * sigma2[:, None] / mean_d.clamp(min=1e-300) ** 2
    z = ((var + 1e-14) / (expected + 1e-14)).log() / (2.0 / n.clamp(min=2.0)).sqrt()
    z = torch.where((n >= JITTER_FRAMES) & ok, z, torch.full_like(z, math.inf))
    per = torch.full((b, k), math.inf, dtype=z.dtype, device=y.device)
    per = per.scatter_reduce(1, i, z, "amin").scatter_reduce(1, j, z, "amin")  # [B, K]
    counted = torch.isfinite(per).sum(-1)
    at = (PLANAR_SHARE * (counted - 1).clamp(min=0)).floor().long()
    low = per.sort(-1).values.gather(1, at[:, None])[:, 0]
    return torch.where(counted > 0, low, out)


#: a 3-D scene is a planar mechanism seen in 3-D where its keypoints lie in one plane: the
#: spread of every seen position off its best plane is below FLAT_BELOW times its spread along
#: the plane's shorter axis (`out_of_plane`). A planar chain at 3 % noise of a link stays below
#: half of it, a chain moving in 3-D above twice it (tests/test_structure_learning/
#: test_views_projected.py)
FLAT_BELOW = 0.1


def out_of_plane(keypoints: torch.Tensor, mask: torch.Tensor) -> torch.Tensor:
    """keypoints [B, K, T, 3] (NaN where missing), mask [B, K] -> [B]: the third singular value
    of each scene's centred positions (every keypoint of every frame) over its second; 0 for a
    planar scene, up to 1 for one that fills space (0 where fewer than three points are seen)."""
    out = torch.zeros(keypoints.shape[0], dtype=torch.float64, device=keypoints.device)
    for n in range(keypoints.shape[0]):
        x = keypoints[n][mask[n]].reshape(-1, keypoints.shape[-1]).double()
        x = x[torch.isfinite(x).all(-1)]
        if len(x) < 3:
            continue
        s = torch.linalg.svdvals(x - x.mean(0))
        out[n] = s[2] / s[1] if s[1] > 0 else 0.0
    return out
