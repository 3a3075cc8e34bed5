"""MuJoCo side: Jacobians against finite differences, closed loops, the built geometry."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from arms.build import compile_scene
from arms.families import blueprint, draw_dimensions, get_family


def _scene(family: str, ee: str, dynamic: bool, seed: int = 0):
    fam = get_family(family)
    rng = np.random.default_rng(seed)
    bp = blueprint(fam, ee, draw_dimensions(fam, rng, 0.2, 0.4))
    sm = compile_scene([bp], np.array([[0.1, -0.2, 0.7]]), dynamic)
    return bp, sm


@pytest.mark.parametrize(
    "family,ee,dynamic",
    [("parallel5", "fork", True), ("branch4", "tbar", False), ("truss4", "triangle", True)],
)
def test_jacobian_matches_finite_differences(family, ee, dynamic):
    bp, sm = _scene(family, ee, dynamic)
    m, d = sm.model, sm.data
    rng = np.random.default_rng(1)
    q0 = rng.uniform(-1.0, 1.0, m.nq) * 0.5
    eps = 1e-6
    for site in [sm.tip_sites[0], int(sm.keypoint_sites[0][-1])]:
        d.qpos[:] = q0
        mujoco.mj_kinematics(m, d)
        mujoco.mj_comPos(m, d)
        jac = np.zeros((3, m.nv))
        mujoco.mj_jacSite(m, d, jac, None, site)
        fd = np.zeros((3, m.nv))
        for v in range(m.nv):
            for sign in (1, -1):
                d.qpos[:] = q0
                d.qpos[v] += sign * eps
                mujoco.mj_kinematics(m, d)
                fd[:, v] += sign * d.site_xpos[site] / (2 * eps)
        np.testing.assert_allclose(jac, fd, atol=1e-7)
        assert np.abs(jac).max() > 0.1  # the arm really moves the site


def test_coupling_keeps_the_parallelogram_closed():
    """Moving the master hinge with its coupled hinges leaves the connect sites together."""
    bp, sm = _scene("parallel4", "tip", False)
    m, d = sm.model, sm.data
    hq = sm.hinge_qpos[0]
    ((a, c),) = sm.loop_sites
    rng = np.random.default_rng(2)
    for _ in range(20):
        q = np.zeros(m.nq)
        for h in bp.free_hinges:
            q[hq[h]] = rng.uniform(-2, 2)
        for h, combo in bp.couplings.items():
            q[hq[h]] = sum(k * q[hq[master]] for master, k in combo.items())
        d.qpos[:] = q
        mujoco.mj_kinematics(m, d)
        assert np.linalg.norm(d.site_xpos[a] - d.site_xpos[c]) < 1e-12
    # and breaking the coupling opens it: the check can fail
    d.qpos[hq["hc3"]] += 0.3
    mujoco.mj_kinematics(m, d)
    assert np.linalg.norm(d.site_xpos[a] - d.site_xpos[c]) > 1e-3


def test_loop_is_a_connect_equality_and_contacts_are_off():
    _, sm = _scene("parallel3", "fork", True)
    m = sm.model
    assert m.neq == 1 and m.eq_type[0] == mujoco.mjtEq.mjEQ_CONNECT
    assert m.eq_objtype[0] == mujoco.mjtObj.mjOBJ_SITE
    arm_geoms = [g for g in range(m.ngeom) if m.geom_bodyid[g] != 0]
    assert arm_geoms and all(
        m.geom_contype[g] == 0 and m.geom_conaffinity[g] == 0 for g in arm_geoms
    )
    hinge = m.jnt_type == mujoco.mjtJoint.mjJNT_HINGE
    np.testing.assert_allclose(m.jnt_axis[hinge], np.tile([0, 0, 1.0], (hinge.sum(), 1)))
    assert (m.jnt_type == mujoco.mjtJoint.mjJNT_SLIDE).sum() == 4  # 3 links + the loop bar


def test_reused_model_equals_fresh_compile():
    """A cached scene with new sizes written in computes what a fresh compile computes."""
    from arms.build import ScenePool

    fam = get_family("parallel5")
    pool = ScenePool()
    poses = np.array([[0.3, 0.1, -1.0]])
    bp1 = blueprint(fam, "fork", draw_dimensions(fam, np.random.default_rng(5), 0.2, 0.4))
    bp2 = blueprint(fam, "fork", draw_dimensions(fam, np.random.default_rng(6), 0.2, 0.4))
    reused = pool.acquire([bp1], poses, True)
    pool.release(reused)
    reused = pool.acquire([bp2], poses, True)
    fresh = compile_scene([bp2], poses, True)
    q = np.random.default_rng(7).uniform(-1, 1, fresh.model.nq)
    for sm in (reused, fresh):
        sm.data.qpos[:] = q
        mujoco.mj_kinematics(sm.model, sm.data)
    np.testing.assert_allclose(reused.data.site_xpos, fresh.data.site_xpos, atol=1e-12)
    np.testing.assert_allclose(reused.model.geom_size, fresh.model.geom_size, atol=1e-12)
