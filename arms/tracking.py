"""Damped-least-squares IK tracking of end-effector paths, for a batch of scenes in lockstep.

Planar arms track x-y targets (D = 2), spatial arms x-y-z targets (D = 3); D is the last axis
of `targets`.

Per frame and scene: `mj_kinematics`, `mj_comPos`, one `mj_jacSite` per arm tip, one DLS step
(warm-started from the previous frame) with a null-space term that pulls the free hinges toward
a moving posture reference, so redundant joints move too. Coupled hinges (parallelograms)
follow their masters through the selection matrix S, which keeps every loop closed exactly.
The small linear algebra runs batched in numpy, over padded arrays of a fixed size: the result
of a scene does not depend on which other scenes share its batch.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from arms.build import SceneModel


@dataclass
class TrackingProblem:
    """Padded inputs of a batch: B scenes, NO arms each, NV dofs, NZ free hinges per arm.

    S: [B, NO, NZ, NV] hinge value per free variable; z0: [B, NO, NZ]; slides: [T, B, NV]
    prescribed joint values (link slides and free-base joints; 0 at the tracked hinges);
    targets: [T, B, NO, D] (D = 2 planar, 3 spatial); posture: [T, B, NO, NZ];
    damping: [B, NO] (lambda squared).
    """

    scenes: list[SceneModel]
    S: np.ndarray
    z0: np.ndarray
    slides: np.ndarray
    targets: np.ndarray
    posture: np.ndarray
    damping: np.ndarray
    gain: float
    n_sites: int  # padded
    #: drive the free hinges along `posture` itself (no tracking; `targets` are not read)
    joint_drive: bool = False


def _gathers(p: TrackingProblem):
    """Index maps that turn mj_jacSite's flat [3, nv] output of every scene into batch arrays.

    With jf = the flat Jacobian buffer (a zero at index -1):
      J_red[b, o, r, k] = sum_c coef[b, o, c, k] * jf[jidx[b, o, c, r, k]]  (c: dofs z_k drives)
      qpos[b, v] = z.ravel()[qsrc[b, v]] * qcoef[b, v] + slides[b, v]
      tip motion of a slide step = sum_v jf[sidx[b, o, r, v]] * dslides[b, v]
    """
    T, B, NV = p.slides.shape
    NO, NZ = p.S.shape[1], p.S.shape[2]
    D = p.targets.shape[-1]
    F = 3 * NV + 1
    zero = B * NO * F - 1  # the last slot of the buffer is never written
    C = 3  # the master and up to two coupled hinges (a parallelogram's bar and coupler)
    jidx = np.full((B, NO, C, D, NZ), zero, dtype=np.intp)
    coef = np.zeros((B, NO, C, 1, NZ))
    qsrc = np.zeros((B, NV), dtype=np.intp)
    qcoef = np.zeros((B, NV))
    sidx = np.full((B, NO, D, NV), zero, dtype=np.intp)
    nv = np.array([sm.model.nv for sm in p.scenes])
    b, o, k, v = np.nonzero(p.S)  # row-major: the entries of one (b, o, k) are consecutive
    first = np.r_[True, (b[1:] != b[:-1]) | (o[1:] != o[:-1]) | (k[1:] != k[:-1])]
    start = np.maximum.accumulate(np.where(first, np.arange(len(b)), 0))
    c = np.arange(len(b)) - start  # which of the (up to 3) dofs driven by z_k
    if len(c) and c.max() >= C:
        raise ValueError("a hinge drives more than two coupled hinges")
    base = (b * NO + o) * F
    for r in range(D):  # row r of mj_jacSite's [3, nv] output
        jidx[b, o, c, r, k] = base + r * nv[b] + v
    coef[b, o, c, 0, k] = p.S[b, o, k, v]
    qsrc[b, v] = (b * NO + o) * NZ + k
    qcoef[b, v] = p.S[b, o, k, v]
    moving = np.any(p.slides != 0, axis=0)  # [B, NV]
    mb, mv = np.nonzero(moving)
    for oo in range(NO):
        mbase = (mb * NO + oo) * F
        for r in range(D):
            sidx[mb, oo, r, mv] = mbase + r * nv[mb] + mv
    return jidx, coef, qsrc, qcoef, sidx


def track(p: TrackingProblem) -> tuple[np.ndarray, np.ndarray]:
    """Run the batch; returns site positions [T, B, NS, D] and qpos [T, B, NV] of every frame."""
    T, B, NV = p.slides.shape
    D = p.targets.shape[-1]
    NO, NS = p.S.shape[1], p.n_sites
    F = 3 * NV + 1
    jac = np.zeros((B, NO, F))
    jf = jac.reshape(-1)
    X = np.zeros((B, NS, 3))
    jidx, coef, qsrc, qcoef, sidx = _gathers(p)
    dynamic = bool(np.any(p.slides))
    dslides = np.diff(p.slides, axis=0)[:, :, None, None, :]  # [T-1, B, 1, 1, NV]
    z = p.z0.copy()  # [B, NO, NZ]
    Q = z.reshape(-1)[qsrc] * qcoef + p.slides[0]
    tips = np.array([sm.tip_sites for sm in p.scenes], dtype=np.intp)  # [B, NO]
    bidx = np.arange(B)[:, None]
    items = []
    for b, sm in enumerate(p.scenes):
        nv = sm.model.nv
        jv = [(jac[b, o, : 3 * nv].reshape(3, nv), s) for o, s in enumerate(sm.tip_sites)]
        items.append(
            (
                sm.model,
                sm.data,
                sm.data.qpos,
                Q[b, :nv],
                sm.data.site_xpos,
                X[b, : sm.model.nsite],
                jv,
            )
        )
    rec = np.empty((T, B, NS, D))
    qrec = np.empty((T, B, NV))
    lam_eye = p.damping[..., None, None] * np.eye(D)  # [B, NO, D, D]
    adj_sign = np.array([[1.0, -1.0], [-1.0, 1.0]])  # A[::-1, ::-1] * sign = adjugate of A
    gain = p.gain
    kin, com, jsite = mujoco.mj_kinematics, mujoco.mj_comPos, mujoco.mj_jacSite
    for t in range(T):
        for m, d, qdst, qsrc_b, sxpos, xdst, jv in items:
            qdst[:] = qsrc_b
            kin(m, d)
            if not p.joint_drive:  # driven hinges need no Jacobian
                com(m, d)
                for jo, s in jv:
                    jsite(m, d, jo, None, s)
            xdst[:] = sxpos
        rec[t] = X[:, :, :D]
        qrec[t] = Q
        if t == T - 1:
            break
        if p.joint_drive:
            z[:] = p.posture[t + 1]
            Q[:] = z.reshape(-1)[qsrc] * qcoef + p.slides[t + 1]
            continue
        e = p.targets[t + 1] - X[bidx, tips, :D]  # [B, NO, D]
        if dynamic:  # the slide change of this step moves the tip too: feed it forward
            e -= (jf[sidx] * dslides[t]).sum(-1)
        Jr = (jf[jidx] * coef).sum(axis=2)  # [B, NO, D, NZ]
        w = gain * (p.posture[t + 1] - z)  # null-space pull toward the posture, [B, NO, NZ]
        r = e - (Jr * w[:, :, None, :]).sum(-1)  # [B, NO, D]
        A = (Jr[:, :, :, None, :] * Jr[:, :, None, :, :]).sum(-1) + lam_eye  # J J^T + l^2 I
        if D == 2:  # the 2x2 inverse by its adjugate, elementwise
            det = A[..., 0, 0] * A[..., 1, 1] - A[..., 0, 1] * A[..., 1, 0]
            y = (A[..., ::-1, ::-1] * adj_sign * r[..., None, :]).sum(-1) / det[..., None]
        else:  # one LAPACK solve per matrix: still independent of the batch
            y = np.linalg.solve(A, r[..., None])[..., 0]
        z += w + (Jr * y[..., None]).sum(-2)  # dz = w + J^T (J J^T + l^2 I)^-1 (e - J w)
        Q[:] = z.reshape(-1)[qsrc] * qcoef + p.slides[t + 1]
    return rec, qrec
