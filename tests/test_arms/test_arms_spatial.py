"""Spatial arms: joints about different axes and ball joints, tracked to 3-D targets."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest
from helpers.arms import arms_config, file_hash, make

from arms.build import compile_scene
from arms.camera import CameraView, project
from arms.dataset import UserError, regenerate, validate
from arms.families import (
    JOINT_AXES,
    LINK_TYPES,
    REGISTRY,
    Family,
    blueprint,
    draw_dimensions,
    get_family,
)
from arms.schema import read_episodes

SPATIAL = [f for f in REGISTRY if f.startswith("spatial_")]


def test_spatial_families_mirror_the_planar_graphs():
    assert len(SPATIAL) == 8
    assert {c for f in SPATIAL for c in get_family(f).joints} == set(JOINT_AXES)
    rng = np.random.default_rng(0)
    for name in SPATIAL:
        fam, planar = get_family(name), get_family(name.removeprefix("spatial_"))
        assert fam.spatial and not planar.spatial
        assert {"ball", "y"} & set(fam.joints)  # some joint turns out of the plane
        for ee in fam.end_effectors:
            a = blueprint(fam, ee, draw_dimensions(fam, rng, 0.2, 0.4))
            b = blueprint(planar, ee, draw_dimensions(planar, rng, 0.2, 0.4))
            np.testing.assert_array_equal(a.adjacency(), b.adjacency())
            # a ball is three hinges: two joint variables more than the planar arm
            balls = fam.joints.count("ball")
            assert len(a.free_hinges) == len(b.free_hinges) + 2 * balls


def test_bad_joint_declarations_are_refused():
    with pytest.raises(ValueError, match="ball"):
        Family("bad", 3, parallelograms=(2,), joints=("z", "ball", "y"))
    with pytest.raises(ValueError, match="codes"):
        Family("bad", 3, joints=("z", "y"))
    with pytest.raises(ValueError, match="not one of"):
        Family("bad", 2, joints=("z", "w"))


def test_mixing_planar_and_spatial_families_is_refused():
    cfg = arms_config("dataset=fixed", "dataset.families=[chain3,spatial_chain3]")
    with pytest.raises(UserError, match="mixes planar and spatial"):
        validate(cfg)


@pytest.mark.parametrize(
    "family,ee,dynamic",
    [("spatial_parallel5", "fork", True), ("spatial_branch4", "tbar", False)],
)
def test_spatial_jacobian_matches_finite_differences(family, ee, dynamic):
    fam = get_family(family)
    bp = blueprint(fam, ee, draw_dimensions(fam, np.random.default_rng(0), 0.2, 0.4))
    sm = compile_scene([bp], np.array([[0.1, -0.2, 0.7]]), dynamic)
    m, d = sm.model, sm.data
    q0 = np.random.default_rng(1).uniform(-0.5, 0.5, m.nq)
    site = sm.tip_sites[0]
    d.qpos[:] = q0
    mujoco.mj_kinematics(m, d)
    mujoco.mj_comPos(m, d)
    jac = np.zeros((3, m.nv))
    mujoco.mj_jacSite(m, d, jac, None, site)
    fd = np.zeros((3, m.nv))
    eps = 1e-6
    for v in range(m.nv):
        for sign in (1, -1):
            d.qpos[:] = q0
            d.qpos[v] += sign * eps
            mujoco.mj_kinematics(m, d)
            fd[:, v] += sign * d.site_xpos[site] / (2 * eps)
    np.testing.assert_allclose(jac, fd, atol=1e-7)
    assert np.abs(jac[2]).max() > 0.1  # the tip moves out of the plane


def test_a_ball_is_three_hinges_in_one_point():
    fam = get_family("spatial_chain3")
    bp = blueprint(fam, "tip", draw_dimensions(fam, np.random.default_rng(0), 0.2, 0.4))
    l1 = next(b for b in bp.bodies if b.name == "l1")
    assert [a for _, a in l1.hinges] == list(JOINT_AXES["ball"])
    assert [n for n, _ in l1.hinges] == ["h1", "h1_1", "h1_2"]
    sm = compile_scene([bp], np.zeros((1, 3)), False)
    m = sm.model
    ids = [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, f"o0/{n}") for n, _ in l1.hinges]
    assert len({int(m.jnt_bodyid[j]) for j in ids}) == 1
    np.testing.assert_allclose(m.jnt_pos[ids], 0.0)


def test_spatial_file_is_3d_and_tracks_its_targets(datasets):
    ep = read_episodes(datasets["spatial_fixed"])
    assert ep.attrs["dim"] == 3 and ep.attrs["motion"] == "spatial"
    assert ep["keypoints"].shape[-1] == 3
    for i in range(len(ep)):
        k = int(ep["n_keypoints"][i])
        z = ep["keypoints"][i][:, :k, 2]
        assert np.ptp(z) > 0.1, i  # really leaves the plane
    assert np.all(ep["joint_range_min"] >= 0.3)  # every hinge of every ball moves too
    cfg = arms_config("dataset=spatial_fixed")
    arm = ep["link_type"] == LINK_TYPES.index("arm")  # [N, E]: the spine links
    reach = np.nansum(np.where(arm, ep["link_length"][:, 0], 0.0), axis=1)
    assert np.all(ep["ik_error"] <= float(cfg.max_ik_error) * reach + 1e-6)


def test_spatial_episodes_regenerate_and_repeat(datasets, tmp_path):
    path = datasets["spatial_dynamic"]
    ep = read_episodes(path)
    r = regenerate(path, 3)
    k = int(ep["n_keypoints"][3])
    np.testing.assert_array_equal(r.keypoints.astype(np.float32), ep["keypoints"][3][:, :k])
    again = make(tmp_path / "again.h5", "dataset=spatial_dynamic")
    assert file_hash(again) == file_hash(path)


def test_a_camera_sees_the_spatial_motion(datasets, tmp_path):
    plain = read_episodes(datasets["spatial_fixed"])
    cam = read_episodes(make(tmp_path / "cam.h5", "dataset=spatial_fixed", "camera=tilted"))
    assert cam.attrs["dim"] == 2 and cam["keypoints"].shape[-1] == 2
    np.testing.assert_array_equal(cam["keypoints_world"], plain["keypoints"])
    np.testing.assert_array_equal(cam["adjacency"], plain["adjacency"])
    for i in (0, len(cam) - 1):
        k = int(cam["n_keypoints"][i])
        view = CameraView.from_array(cam["camera_view"][i])
        img = project(
            cam["keypoints_world"][i][:, :k],
            view,
            cam["camera_centre"][i],
            cam["camera_extent"][i],
        )
        np.testing.assert_allclose(cam["keypoints"][i][:, :k], img, atol=1e-5)


def test_render_draws_spatial_arms_in_an_oblique_view(datasets, tmp_path):
    from arms.render import SPATIAL_VIEW, load_episode, render_episode

    ep = load_episode(datasets["spatial_fixed"], 0)
    assert ep["camera"][0] == SPATIAL_VIEW and ep["keypoints"].shape[-1] == 2
    assert ep["world"].shape[-1] == 3
    out, backend = render_episode(datasets["spatial_fixed"], 0, tmp_path / "s.png", size=64)
    assert out.exists() and backend in ("mujoco", "matplotlib")
