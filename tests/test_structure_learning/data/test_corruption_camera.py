"""3-D keypoints and camera views through the data options: `corrupt.camera` (once, per
episode), `augment.camera` (per training batch), and noise, similarity and merged scenes in
D = 3."""

import numpy as np
import pytest
import torch

from arms.camera import CameraView, plane_homography, project, scene_frame
from structure_learning.data.augment import Augment, augment_batch, merge_scenes, view_batch
from structure_learning.data.corruption import (
    CameraRange,
    Corruption,
    corrupt_keypoints,
    corruption,
    episode_link_scale,
    view_image,
)
from structure_learning.data.synthetic import synthetic_episodes


@pytest.fixture(scope="module")
def planar():
    return synthetic_episodes(n_per_family=2, t=48, seed=0)


@pytest.fixture(scope="module")
def spatial():
    return synthetic_episodes(n_per_family=2, t=48, seed=1, dim=3)


def _valid(ep):
    return np.arange(ep["keypoints"].shape[2])[None, :] < ep["n_keypoints"][:, None]


def _distances(x):  # [T, k, D] -> [T, k, k]
    return np.linalg.norm(x[:, :, None] - x[:, None], axis=-1)


def test_spatial_synthetic_chains_keep_their_link_lengths_in_3d(spatial):
    kp, links = spatial["keypoints"], spatial["links"]
    assert kp.shape[-1] == 3 and spatial.attrs["dim"] == 3
    for e in range(len(kp)):
        ok = links[e][(links[e] >= 0).all(1)]
        d = np.linalg.norm(kp[e][:, ok[:, 0]] - kp[e][:, ok[:, 1]], axis=-1)  # [T, E]
        assert (d.std(0) / d.mean(0)).max() < 1e-5
        assert np.ptp(kp[e][..., 2][:, : spatial["n_keypoints"][e]]) > 0.05  # it leaves the plane


def test_noise_missing_and_similarity_in_3d(spatial):
    kp, n, links = spatial["keypoints"], spatial["n_keypoints"], spatial["links"]
    valid = _valid(spatial)
    scale = episode_link_scale(kp, links)
    noisy = corrupt_keypoints(kp, n, links, Corruption(noise=0.03, missing=0.1))
    assert noisy.shape == kp.shape
    for e in range(len(kp)):
        delta = (noisy[e] - kp[e])[:, valid[e]] / scale[e]
        assert abs(np.nanstd(delta) - 0.03) < 0.004
        assert np.nanstd(delta[..., 2]) > 0.02  # z is noisy too
    holes = np.isnan(noisy).any(-1)
    assert (np.isnan(noisy).all(-1) == holes).all()  # x, y and z go missing together
    turned = corrupt_keypoints(kp, n, links, Corruption(similarity=True))
    for e in range(len(kp)):
        k = n[e]
        ratio = _distances(turned[e][:, :k]) / np.maximum(_distances(kp[e][:, :k]), 1e-9)
        off = ~np.eye(k, dtype=bool)
        # one scale per episode, and a true 3-D turn: z is mixed into x and y
        assert np.ptp(ratio[:, off]) < 1e-4
        assert not np.allclose(turned[e][:, :k, 2] - turned[e][:, :k, 2].mean(),
                               ratio[0, off][0] * (kp[e][:, :k, 2] - kp[e][:, :k, 2].mean()),
                               atol=1e-3)  # fmt: skip


def test_corrupt_camera_is_the_arms_camera_view_drawn_per_episode(planar, spatial):
    spec = Corruption(camera=CameraRange(enabled=True, tilt=(40, 40), perspective=(0.2, 0.3)))
    for ep in (planar, spatial):
        kp, n, links = ep["keypoints"], ep["n_keypoints"], ep["links"]
        out = corrupt_keypoints(kp, n, links, spec)
        assert out.shape == kp.shape[:3] + (2,)
        for e in range(len(kp)):
            k = n[e]
            view = spec.camera.draw(np.random.default_rng([0, e, 0xCA]))
            assert view.tilt == 40 and 0.2 <= view.perspective <= 0.3
            centre, extent = scene_frame(kp[e][:, :k])
            want = project(kp[e][:, :k], view, centre, extent)
            np.testing.assert_allclose(out[e][:, :k], want, atol=1e-5)
            assert np.isnan(out[e][:, k:]).all()
        # episodes outside the list keep x-y; the listed ones move
        some = corrupt_keypoints(kp, n, links, spec, episodes=np.array([2]))
        np.testing.assert_array_equal(some[0], kp[0][..., :2])
        np.testing.assert_array_equal(some[2], out[2])


def test_a_planar_scene_is_seen_through_the_plane_homography(planar):
    kp = planar["keypoints"][0][:, : planar["n_keypoints"][0]]
    view = CameraView(tilt=50, azimuth=30, perspective=0.25, roll=70)
    centre, extent = scene_frame(kp)
    H = plane_homography(view, centre, extent)
    h = np.concatenate([kp, np.ones(kp.shape[:-1] + (1,))], -1) @ H.T
    np.testing.assert_allclose(view_image(kp, view), h[..., :2] / h[..., 2:], atol=1e-5)


def test_camera_keeps_the_other_draws_and_is_off_by_default(planar):
    kp, n, links = planar["keypoints"], planar["n_keypoints"], planar["links"]
    assert not corruption({}).active and not corruption({"camera": {}}).active
    base = {"noise": 0.02, "missing": 0.1}
    plain = corrupt_keypoints(kp, n, links, corruption(base))
    default = corrupt_keypoints(kp, n, links, corruption({**base, "camera": {"enabled": False}}))
    np.testing.assert_array_equal(plain, default)
    # a frontal orthographic camera without roll is a shift: the same noise, the same holes
    frontal = corrupt_keypoints(
        kp, n, links, corruption({**base, "camera": {"enabled": True, "roll": [0, 0]}})
    )
    np.testing.assert_array_equal(np.isnan(frontal), np.isnan(plain))
    for e in range(len(kp)):
        k = n[e]
        shift = frontal[e][:, :k] - plain[e][:, :k]
        centre = scene_frame(kp[e][:, :k])[0][:2]
        np.testing.assert_allclose(np.nanmax(np.abs(shift + centre), axis=(0, 1)), 0, atol=1e-5)
    tilted = corruption({"camera": {"enabled": True, "tilt": [30, 60]}})
    assert "camera tilt 30-60" in tilted.describe() and tilted.active
    for bad, message in [
        ({"camera": {"enabled": True, "tilt": [0, 95]}}, "corrupt.camera.tilt must lie in"),
        ({"camera": {"enabled": True, "perspective": [0.5, 0.1]}}, "low <= high"),
        ({"camera": {"enabled": True, "zoom": 2}}, "unexpected keyword"),
    ]:
        with pytest.raises(ValueError, match=message):
            corruption(bad)


@pytest.mark.parametrize("fixture", ["planar", "spatial"])
def test_view_batch_equals_the_numpy_camera(fixture, request):
    ep = request.getfixturevalue(fixture)
    kp = torch.as_tensor(ep["keypoints"]).permute(0, 2, 1, 3).double()  # [B, K, T, D]
    mask = torch.as_tensor(_valid(ep))
    rng = np.random.default_rng(0)
    camera = CameraRange(enabled=True, tilt=(0, 60), perspective=(0, 0.3))
    views = [camera.draw(rng) for _ in range(len(kp))]
    views[0] = CameraView(tilt=45)  # one orthographic view among the perspective ones
    out = view_batch(kp, mask, views)
    assert out.shape == kp.shape[:3] + (2,)
    for e, view in enumerate(views):
        k = int(ep["n_keypoints"][e])
        want = view_image(ep["keypoints"][e][:, :k], view).swapaxes(0, 1)
        np.testing.assert_allclose(out[e, :k].numpy(), want, atol=1e-5)


def test_augment_camera_draws_fresh_views_per_batch(spatial):
    kp = torch.as_tensor(spatial["keypoints"]).permute(0, 2, 1, 3).float()
    mask = torch.as_tensor(_valid(spatial))
    kp = torch.where(mask[:, :, None, None], kp, torch.nan)
    spec = Augment(noise=0.01, camera=CameraRange(enabled=True, tilt=(20, 60)))
    g = torch.Generator().manual_seed(0)
    a, m = augment_batch(kp, mask, torch.ones(len(kp)), spec, g)
    b, _ = augment_batch(kp, mask, torch.ones(len(kp)), spec, g)
    assert a.shape == kp.shape[:3] + (2,) and torch.equal(m, mask)
    assert torch.isfinite(a[mask]).all() and torch.isnan(a[~mask]).all()
    assert not torch.allclose(a[mask], b[mask])  # another batch, other views
    again, _ = augment_batch(kp, mask, torch.ones(len(kp)), spec, torch.Generator().manual_seed(0))
    assert torch.equal(again.nan_to_num(), a.nan_to_num())  # one seed, one batch
    # tilted views shorten links: the image's lengths vary where the scene's did not
    d = (a[:, :, None] - a[:, None]).norm(dim=-1)  # [B, K, K, T]
    adj = torch.as_tensor(spatial["adjacency"]).bool()
    cv = d.std(-1) / d.mean(-1)
    assert cv[adj].median() > 1e-3


def test_augment_similarity_and_merge_in_3d(spatial):
    kp = torch.as_tensor(spatial["keypoints"]).permute(0, 2, 1, 3).double()
    mask = torch.as_tensor(_valid(spatial))
    kp = torch.where(mask[:, :, None, None], kp, torch.nan)
    g = torch.Generator().manual_seed(0)
    out, _ = augment_batch(kp, mask, torch.ones(len(kp)), Augment(similarity=True), g)
    assert out.shape == kp.shape
    d = lambda x: (x[:, None] - x[None]).norm(dim=-1)  # noqa: E731  [k, T, D] -> [k, k, T]
    for e in range(len(kp)):
        m = mask[e]
        ratio = d(out[e][m]) / d(kp[e][m]).clamp(min=1e-9)
        off = ~torch.eye(int(m.sum()), dtype=torch.bool)
        assert float(ratio[off].max() - ratio[off].min()) < 1e-6  # one rotation and scale
    adj = torch.as_tensor(spatial["adjacency"]).double()
    merged, joined, a = merge_scenes(kp, mask, adj, 1.0, g)
    k = kp.shape[1]
    assert merged.shape == (len(kp), 2 * k, kp.shape[2], 3)
    partner = (torch.arange(len(kp)) + 1) % len(kp)
    for i in range(len(kp)):
        m2 = mask[partner[i]]
        torch.testing.assert_close(d(merged[i, k:][m2]), d(kp[partner[i]][m2]))  # rigid move
        cross = (merged[i, :k][mask[i]][:, None] - merged[i, k:][m2][None]).norm(dim=-1)
        assert cross.min() > 0.0
    assert torch.equal(a[:, k:, k:][:, :3, :3], adj[partner][:, :3, :3] * joined[:, k:][:, :3, None]
                       * joined[:, k:][:, None, :3])  # fmt: skip
