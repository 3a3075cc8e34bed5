"""Camera views and 3-D keypoints: the view rectification of `relational` and 3-D input."""

import numpy as np
import pytest
import torch
from helpers.scenes import chain3d, random_rotation

from arms import camera
from structure_learning import infer_structure, views
from structure_learning.data.synthetic import chain_adjacency
from structure_learning.data.synthetic import planar_chain as chain
from structure_learning.inference.readers import read_keypoints


def link_cv(x: np.ndarray, adjacency: np.ndarray) -> float:
    """The largest coefficient of variation of a link's length over time: x [T, K, D]."""
    i, j = np.nonzero(np.triu(adjacency, 1))
    d = np.linalg.norm(x[:, i] - x[:, j], axis=-1)
    return float((d.std(0) / d.mean(0)).max())


def rectified(x: np.ndarray) -> np.ndarray:
    """views.rectify_plane of one scene [T, K, 2]."""
    kp = torch.from_numpy(np.ascontiguousarray(x.swapaxes(0, 1))[None])
    out = views.rectify_plane(kp, torch.ones(1, x.shape[1], dtype=torch.bool))
    return out[0].numpy().swapaxes(0, 1)


@pytest.mark.parametrize("tilt, perspective", [(30, 0.0), (60, 0.0), (45, 0.3), (60, 0.3)])
def test_a_cameras_view_of_a_chain_is_made_rigid_again(tilt, perspective):
    x = chain(4, t=120, seed=1)
    adjacency = chain_adjacency(4)
    view = camera.CameraView(tilt=tilt, azimuth=35.0, perspective=perspective)
    centre, extent = camera.scene_frame(x)
    image = camera.project(x, view, centre, extent)
    assert link_cv(image, adjacency) > 1e-2  # the view bends every link...
    assert link_cv(rectified(image), adjacency) < 1e-4  # ...and the map straightens them


def test_a_known_affine_map_is_undone():
    x = chain(3, t=100, seed=2)
    adjacency = chain_adjacency(3)
    image = x @ np.array([[1.3, 0.4], [-0.2, 0.6]]).T + np.array([5.0, -2.0])
    assert link_cv(image, adjacency) > 1e-2
    assert link_cv(rectified(image), adjacency) < 1e-5


def test_a_frontal_view_is_left_as_it_is():
    x = chain(4, t=100, seed=3)
    y = rectified(x)
    centred = x - x.mean((0, 1))
    expected = centred / np.sqrt((centred**2).sum(-1).mean())
    np.testing.assert_allclose(y, expected, atol=1e-9)


def _search_batch(seeds, tilt=45.0, perspective=0.25):
    """Tilted camera views of chains, as `views.search` reads them: (x, seen, mask)."""
    images = []
    for n, seed in enumerate(seeds):
        x = chain(4, t=100, seed=seed)
        view = camera.CameraView(tilt=tilt, azimuth=40.0 * n, perspective=perspective)
        centre, extent = camera.scene_frame(x)
        images.append(camera.project(x, view, centre, extent).swapaxes(0, 1))
    kp = torch.from_numpy(np.stack(images))
    mask = torch.ones(kp.shape[:2], dtype=torch.bool)
    return (*views.normalised(kp, mask), mask)


def test_the_refine_steps_use_the_maps_exact_derivatives():
    x, seen, mask = _search_batch([5, 6])
    ends = views.pair_ends(x[:, :, ::4], seen[:, :, ::4], views.near_pairs(x, seen, mask))
    points = views.pair_points(ends, ends.i, ends.j)
    theta = torch.tensor([[0.2, -0.1, 0.05, -0.08], [0.0, 0.0, 0.0, 0.0]], dtype=torch.float64)
    _, _, jac = views.centred_logs(theta, points, ends.w)
    for c in range(4):
        step = torch.zeros_like(theta)
        step[:, c] = 1e-6
        up = views.centred_logs(theta + step, points, ends.w)[0]
        down = views.centred_logs(theta - step, points, ends.w)[0]
        np.testing.assert_allclose(jac[:, c], (up - down) / 2e-6, atol=1e-6)


def test_a_scenes_map_does_not_depend_on_its_batch():
    x, seen, mask = _search_batch([7, 8, 9])
    together = views.search(x, seen, mask)
    assert together.abs().max() > 0.05  # tilted views: the maps are not the identity
    for n in range(3):
        alone = views.search(x[n : n + 1], seen[n : n + 1], mask[n : n + 1])
        np.testing.assert_allclose(alone[0], together[n], atol=1e-12)
    assert torch.equal(views.search(x, seen, mask), together)  # the same input, the same map


def test_the_default_model_finds_the_links_of_a_tilted_view():
    x = chain(4, t=150, seed=4)
    view = camera.CameraView(tilt=50.0, azimuth=120.0, perspective=0.25)
    centre, extent = camera.scene_frame(x)
    result = infer_structure(camera.project(x, view, centre, extent))
    np.testing.assert_array_equal(result.adjacency, chain_adjacency(4))


def test_the_answer_for_3d_keypoints_does_not_change_under_a_rotation():
    x = chain3d(4, seed=5)
    first = infer_structure(x)
    np.testing.assert_array_equal(first.adjacency, chain_adjacency(4))
    for seed in range(3):
        turned = x @ random_rotation(seed).T + np.array([1.0, -2.0, 0.5])
        again = infer_structure(turned)
        np.testing.assert_allclose(again.probabilities, first.probabilities, atol=1e-4)
        np.testing.assert_array_equal(again.adjacency, first.adjacency)


def test_3d_keypoints_through_the_rigidity_baseline():
    x = chain3d(3, seed=6)
    result = infer_structure(x, model="rigidity")
    np.testing.assert_array_equal(result.adjacency, chain_adjacency(3))


def _write(fmt: str, x: np.ndarray, path):
    if fmt == "npz":
        np.savez(path, keypoints=x, names=np.array([f"k{i}" for i in range(x.shape[1])]))
    elif fmt == "npy":
        np.save(path, x)
    elif fmt == "h5":
        import h5py

        with h5py.File(path, "w") as f:
            f["keypoints"] = x
    else:
        lines = ["frame,keypoint,x,y,z"]
        for t in range(x.shape[0]):
            for k in range(x.shape[1]):
                v = ["" if np.isnan(c) else repr(float(c)) for c in x[t, k]]
                lines.append(f"{t},{k}," + ",".join(v))
        path.write_text("\n".join(lines) + "\n")
    return path


@pytest.mark.parametrize("fmt", ["npz", "npy", "h5", "csv"])
def test_3d_keypoints_through_every_reader(fmt, tmp_path):
    x = chain3d(3, t=150, seed=7)
    x[5, 1] = np.nan  # a missing keypoint in one frame
    data = read_keypoints(_write(fmt, x, tmp_path / f"kp.{fmt}"))
    assert data.keypoints.shape == (150, 4, 3)
    np.testing.assert_allclose(data.keypoints, x, equal_nan=True)
    result = infer_structure(data.keypoints)
    np.testing.assert_array_equal(result.adjacency, chain_adjacency(3))


def test_a_feature_model_says_it_reads_x_y_only(tiny_packaged):
    from structure_learning.inference.readers import InputError

    with pytest.raises(InputError, match="reads x-y keypoints only"):
        infer_structure(chain3d(3, t=80), checkpoint=str(tiny_packaged))
