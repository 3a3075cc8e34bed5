"""The camera model: known affine maps and homographies, and MuJoCo's own projection."""

from __future__ import annotations

import math

import numpy as np
import pytest

from arms.camera import (
    CameraView,
    axes,
    mujoco_camera,
    plane_homography,
    project,
    sample_view,
    scene_frame,
    to_pixels,
)


def _rot(deg: float) -> np.ndarray:
    a = math.radians(deg)
    return np.array([[math.cos(a), -math.sin(a)], [math.sin(a), math.cos(a)]])


@pytest.mark.parametrize("tilt, azimuth, roll", [(0, 0, 0), (30, 0, 0), (45, 70, 0), (60, 200, 25)])
def test_orthographic_tilt_is_the_known_affine_map(tilt, azimuth, roll):
    rng = np.random.default_rng(1)
    pts = rng.uniform(-1, 1, size=(50, 2))
    centre = np.array([0.3, -0.2])
    view = CameraView(tilt=tilt, azimuth=azimuth, roll=roll)
    # foreshortening by cos(tilt) across the tilt axis, then the roll of the image
    A = _rot(roll) @ _rot(azimuth) @ np.diag([1.0, math.cos(math.radians(tilt))]) @ _rot(-azimuth)
    expected = (pts - centre) @ A.T
    np.testing.assert_allclose(project(pts, view, centre, extent=2.0), expected, atol=1e-12)
    # the same through 3-D input on the plane z = 0
    pts3 = np.column_stack([pts, np.zeros(len(pts))])
    np.testing.assert_allclose(project(pts3, view, [*centre, 0.0], 2.0), expected, atol=1e-12)
    H = plane_homography(view, centre, 2.0)
    np.testing.assert_allclose(H[2], [0, 0, 1])
    np.testing.assert_allclose(H[:2, :2], A, atol=1e-12)


def test_perspective_tilt_about_x_is_the_known_homography():
    # camera tilted t about the x axis, at distance d = extent / perspective from the origin:
    # (x, y, 0) -> (x, y cos t) d / (d + y sin t), i.e. H = [[1,0,0],[0,cos t,0],[0,sin t/d,1]]
    t, s, extent = 40.0, 0.3, 1.5
    d = extent / s
    c, sn = math.cos(math.radians(t)), math.sin(math.radians(t))
    H = np.array([[1.0, 0, 0], [0, c, 0], [0, sn / d, 1.0]])
    pts = np.random.default_rng(2).uniform(-0.75, 0.75, size=(60, 2))
    hom = np.column_stack([pts, np.ones(len(pts))]) @ H.T
    expected = hom[:, :2] / hom[:, 2:]
    view = CameraView(tilt=t, azimuth=0.0, perspective=s)
    got = project(pts, view, np.zeros(2), extent)
    np.testing.assert_allclose(got, expected, atol=1e-12)
    Hc = plane_homography(view, np.zeros(2), extent)
    np.testing.assert_allclose(Hc / Hc[2, 2], H, atol=1e-12)
    # perspective really is not affine: a fitted affine map leaves residuals
    X = np.column_stack([pts, np.ones(len(pts))])
    coef, *_ = np.linalg.lstsq(X, got, rcond=None)
    assert np.abs(X @ coef - got).max() > 1e-3


def test_perspective_view_of_the_plane_is_a_homography_for_any_view():
    rng = np.random.default_rng(3)
    for _ in range(5):
        view = sample_view(rng, (0, 60), (0, 360), (0.05, 0.4), (0, 360))
        centre = rng.uniform(-1, 1, size=2)
        pts = centre + rng.uniform(-0.5, 0.5, size=(40, 2))
        got = project(pts, view, centre, 1.0)
        H = plane_homography(view, centre, 1.0)
        hom = np.column_stack([pts, np.ones(len(pts))]) @ H.T
        np.testing.assert_allclose(got, hom[:, :2] / hom[:, 2:], atol=1e-12)
        # in world units at the depth of the centre: the centre is the origin, scale 1 there
        np.testing.assert_allclose(project(centre, view, centre, 1.0), [0.0, 0.0], atol=1e-15)


def test_axes_are_a_rotation_and_frontal_is_identity():
    np.testing.assert_allclose(axes(CameraView()), np.eye(3), atol=1e-15)
    R = axes(CameraView(tilt=50, azimuth=123, roll=17))
    np.testing.assert_allclose(R.T @ R, np.eye(3), atol=1e-12)
    assert np.isclose(np.linalg.det(R), 1.0)
    # the image plane meets the plane of motion at the tilt angle
    assert np.isclose(math.degrees(math.acos(R[2, 2])), 50.0)


def test_sample_view_is_seeded_and_in_range():
    a = sample_view(np.random.default_rng(5), (10, 60), (0, 360), (0, 0.3))
    b = sample_view(np.random.default_rng(5), (10, 60), (0, 360), (0, 0.3))
    c = sample_view(np.random.default_rng(6), (10, 60), (0, 360), (0, 0.3))
    assert a == b and a != c
    views = [sample_view(np.random.default_rng(i), (10, 60), (0, 360), (0, 0.3)) for i in range(50)]
    assert all(10 <= v.tilt <= 60 and 0 <= v.perspective <= 0.3 for v in views)
    assert all(0 <= v.azimuth < 360 and v.roll == 0 for v in views)
    with pytest.raises(ValueError, match="tilt"):
        CameraView(tilt=95)
    with pytest.raises(ValueError, match="perspective"):
        CameraView(perspective=1.2)


def test_scene_frame_ignores_nan():
    pts = np.array([[[0.0, 0.0], [2.0, 1.0]], [[np.nan, np.nan], [1.0, -1.0]]])
    centre, extent = scene_frame(pts)
    np.testing.assert_allclose(centre, [1.0, 0.0, 0.0])
    assert extent == 2.0


def _camera_xml(cam: dict, points: np.ndarray, radius: float) -> str:
    pos = " ".join(f"{v:.12g}" for v in cam["pos"])
    xy = " ".join(f"{v:.12g}" for v in cam["xyaxes"])
    geoms = "".join(
        f'<geom type="sphere" size="{radius}" pos="{p[0]:.12g} {p[1]:.12g} {p[2]:.12g}" '
        f'rgba="1 0 0 1"/>'
        for p in points
    )
    return (
        '<mujoco><visual><global offwidth="200" offheight="200"/>'
        '<headlight ambient="1 1 1" diffuse="0 0 0" specular="0 0 0"/></visual>'
        f'<worldbody><camera name="view" pos="{pos}" xyaxes="{xy}" fovy="{cam["fovy"]:.12g}" '
        f'projection="{cam["projection"]}"/>{geoms}</worldbody></mujoco>'
    )


VIEWS = [
    CameraView(),
    CameraView(tilt=45, azimuth=30),
    CameraView(tilt=60, azimuth=250, perspective=0.3, roll=20),
]


@pytest.mark.parametrize("view", VIEWS)
def test_mujoco_camera_pose_matches_project(view):
    import mujoco

    rng = np.random.default_rng(7)
    pts = rng.uniform(-0.5, 0.5, size=(6, 3))
    centre, extent = np.array([0.2, -0.1, 0.05]), 1.0
    cam = mujoco_camera(view, centre, extent)
    m = mujoco.MjModel.from_xml_string(_camera_xml(cam, pts, 0.01))
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)
    R = d.cam_xmat[0].reshape(3, 3)  # columns: camera x, y, z (MuJoCo looks along -z)
    q = (pts - d.cam_xpos[0]) @ R
    if view.perspective == 0:
        assert m.cam_projection[0] == mujoco.mjtProjection.mjPROJ_ORTHOGRAPHIC
        img = q[:, :2]
    else:
        dist = extent / view.perspective
        img = q[:, :2] * dist / -q[:, 2:3]  # pinhole, scaled to world units at the centre
    np.testing.assert_allclose(img, project(pts, view, centre, extent), atol=1e-9)


@pytest.mark.parametrize("view", VIEWS)
def test_mujoco_render_shows_the_projected_point(view):
    """A red sphere rendered through `mujoco_camera` lands at `project`'s pixel."""
    import mujoco

    from arms.gl import render_problem

    if render_problem():
        pytest.skip(render_problem())

    size, extent = 200, 1.0
    centre = np.array([0.2, -0.1, 0.0])
    p = centre + np.array([0.25, 0.15, 0.1])
    cam = mujoco_camera(view, centre, extent)
    m = mujoco.MjModel.from_xml_string(_camera_xml(cam, p[None], 0.015))
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)
    try:
        with mujoco.Renderer(m, size, size) as r:
            r.update_scene(d, camera="view")
            img = r.render().astype(float)
    except Exception as err:  # pragma: no cover - the probe rendered, this did not
        pytest.fail(f"MuJoCo rendering failed after its probe succeeded: {err}")
    red = (img[..., 0] > 100) & (img[..., 1] < 60)
    assert red.sum() > 10
    rows, cols = np.nonzero(red)
    got = np.array([cols.mean() + 0.5, rows.mean() + 0.5])
    expected = to_pixels(project(p, view, centre, extent), 1.2 * extent, size)
    np.testing.assert_allclose(got, expected, atol=1.0)
