"""The camera option of the generator: a planar scene seen through a known affine map and a
known homography keeps its ground-truth edges; files without a camera are those of before."""

from __future__ import annotations

import math

import h5py
import numpy as np
import pytest
from helpers.arms import make

from arms.camera import CameraView, project
from arms.dataset import regenerate
from arms.schema import SchemaError, read_episodes


def _rot(deg: float) -> np.ndarray:
    a = math.radians(deg)
    return np.array([[math.cos(a), -math.sin(a)], [math.sin(a), math.cos(a)]])


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    root = tmp_path_factory.mktemp("camera")
    fixed = ["camera.enabled=true", "camera.azimuth=[30,30]"]
    return {
        "plain": make(root / "plain.h5", "dataset=fixed"),
        # orthographic, tilt 40 deg about the axis at 30 deg: a known affine map
        "affine": make(root / "affine.h5", "dataset=fixed", *fixed, "camera.tilt=[40,40]"),
        # tilt 35 deg about the x axis, perspective 0.25: a known homography
        "homography": make(
            root / "homography.h5",
            "dataset=fixed",
            "camera.enabled=true",
            "camera.azimuth=[0,0]",
            "camera.tilt=[35,35]",
            "camera.perspective=[0.25,0.25]",
        ),
        "random": make(root / "random.h5", "dataset=multi_dynamic", "camera=tilted"),
    }


def _valid(ep, i):
    k = int(ep["n_keypoints"][i])
    return k, ep["links"][i][ep["links"][i][:, 0] >= 0]


@pytest.mark.parametrize("name", ["affine", "homography"])
def test_known_map_keeps_the_ground_truth_edges(files, name):
    plain, cam = read_episodes(files["plain"]), read_episodes(files[name])
    assert len(cam) == len(plain) > 0
    # the scene is the one made without a camera: same points, same graph, same lengths
    for key in ("adjacency", "links", "n_keypoints", "object_id", "seed", "structure"):
        np.testing.assert_array_equal(cam[key], plain[key], err_msg=key)
    np.testing.assert_array_equal(cam["link_length"], plain["link_length"])
    np.testing.assert_array_equal(cam["keypoints_world"], plain["keypoints"])
    assert cam["keypoints"].shape == plain["keypoints"].shape and cam.attrs["dim"] == 2
    for i in range(len(cam)):
        k, links = _valid(cam, i)
        world = cam["keypoints_world"][i][:, :k].astype(np.float64)
        c = cam["camera_centre"][i]
        np.testing.assert_allclose(c[:2], 0.5 * (world.min((0, 1)) + world.max((0, 1))), atol=1e-6)
        assert c[2] == 0.0
        rel = world - c[:2]
        if name == "affine":
            A = _rot(30) @ np.diag([1.0, math.cos(math.radians(40))]) @ _rot(-30)
            expected = rel @ A.T
        else:
            d = cam["camera_extent"][i] / 0.25
            t = math.radians(35)
            den = 1.0 + rel[..., 1] * math.sin(t) / d
            expected = np.stack([rel[..., 0], rel[..., 1] * math.cos(t)], -1) / den[..., None]
        np.testing.assert_allclose(cam["keypoints"][i][:, :k], expected, atol=2e-6)
        # rigid links of the world change their length in the image (the camera is real) ...
        img = cam["keypoints"][i][:, :k].astype(np.float64)
        wl = np.linalg.norm(world[:, links[:, 0]] - world[:, links[:, 1]], axis=-1)
        il = np.linalg.norm(img[:, links[:, 0]] - img[:, links[:, 1]], axis=-1)
        assert np.ptp(wl, axis=0).max() < 1e-5 * wl.max()
        assert np.ptp(il, axis=0).max() > 1e-3 * il.max()
        assert np.isnan(cam["keypoints"][i][:, k:]).all()


def test_random_views_are_drawn_per_episode_and_regenerate(files):
    ep = read_episodes(files["random"])
    views = [CameraView.from_array(v) for v in ep["camera_view"]]
    assert len({v.tilt for v in views}) == len(views)
    assert all(0 <= v.tilt <= 60 and 0 <= v.perspective <= 0.3 for v in views)
    for i in (0, len(ep) - 1):
        k, _ = _valid(ep, i)
        img = project(
            ep["keypoints_world"][i][:, :k],
            views[i],
            ep["camera_centre"][i],
            ep["camera_extent"][i],
        )
        np.testing.assert_allclose(img, ep["keypoints"][i][:, :k], atol=1e-5)
        r = regenerate(files["random"], i)
        assert r.camera == views[i]
        np.testing.assert_array_equal(r.keypoints.astype(np.float32), ep["keypoints"][i][:, :k])


def test_no_camera_writes_no_camera_arrays(files):
    with h5py.File(files["plain"], "r") as f:
        assert not any(k.startswith(("camera", "keypoints_world")) for k in f)
        assert "camera" not in f.attrs["config"]
        assert f.attrs["dim"] == 2 and f.attrs["motion"] == "planar"


def test_version_1_files_are_read_and_others_refused(files, tmp_path):
    old = tmp_path / "v1.h5"
    old.write_bytes(files["plain"].read_bytes())
    with h5py.File(old, "a") as f:  # a file as version 1 wrote it
        f.attrs["schema_version"] = 1
        del f.attrs["dim"], f.attrs["motion"]
    ep = read_episodes(old)
    assert ep.attrs["dim"] == 2 and ep["keypoints"].shape[-1] == 2
    with h5py.File(old, "a") as f:
        f.attrs["schema_version"] = 7
    with pytest.raises(SchemaError, match="regenerate"):
        read_episodes(old)


def test_render_draws_through_the_camera(files, tmp_path):
    from arms.render import load_episode, render_episode

    ep = load_episode(files["random"], 0)
    assert ep["camera"] is not None and ep["world"].shape == ep["keypoints"].shape
    out, backend = render_episode(files["random"], 0, tmp_path / "c.png", size=64)
    assert out.exists() and backend in ("mujoco", "matplotlib")
