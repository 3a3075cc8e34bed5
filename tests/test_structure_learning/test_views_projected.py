"""Planar scenes and 3-D motion through one camera: `views.planar_excess`, the relational
model's second set of weights for projected scenes (`projected: true`), its third for 3-D input
(`spatial: true`), and `join`."""

import numpy as np
import pytest
import torch
from helpers.scenes import chain3d, random_rotation

from arms import camera
from structure_learning import views
from structure_learning.data.synthetic import planar_chain as chain
from structure_learning.inference.cli import main as cli
from structure_learning.inference.packaged import (
    ModelFileError,
    PackagedModel,
    join_projected,
    load_packaged,
    save_packaged,
)
from structure_learning.inference.predictor import predictor_from_packaged
from structure_learning.models.relational import SURE_MARGIN, Relational, RelationalConfig


def excess(x: np.ndarray) -> float:
    """planar_excess of one rectified scene [T, K, 2]."""
    kp = torch.from_numpy(np.ascontiguousarray(x.swapaxes(0, 1))[None])
    mask = torch.ones(1, x.shape[1], dtype=torch.bool)
    return float(views.planar_excess(views.rectify_plane(kp, mask), mask)[0])


def tilted_chain(seed: int = 1) -> np.ndarray:
    x = chain(4, t=120, seed=seed)
    view = camera.CameraView(tilt=45.0, azimuth=35.0, perspective=0.25)
    centre, extent = camera.scene_frame(x)
    return camera.project(x, view, centre, extent)


def projected_chain(seed: int = 0) -> np.ndarray:
    """A chain moving in 3-D, seen by an orthographic camera: [T, K, 2]."""
    return (chain3d(4, t=150, seed=seed) @ random_rotation(seed).T)[..., :2]


def with_noise(x: np.ndarray, sigma: float, seed: int = 0) -> np.ndarray:
    """Gaussian noise of sigma times the scene's mean near-neighbour distance."""
    d = np.linalg.norm(x[0, :, None] - x[0, None], axis=-1)
    np.fill_diagonal(d, np.inf)
    scale = d.min(1).mean()
    return x + np.random.default_rng(seed).normal(0.0, sigma * scale, x.shape)


@pytest.mark.parametrize("sigma", [0.0, 0.01, 0.03])
def test_a_planar_scene_under_a_view_has_a_rigid_part_noisy_or_not(sigma):
    assert excess(with_noise(tilted_chain(), sigma)) < views.PROJECTED_FROM


@pytest.mark.parametrize("seed", [0, 1])
@pytest.mark.parametrize("sigma", [0.0, 0.003])
def test_3d_motion_through_one_camera_has_none(seed, sigma):
    assert excess(with_noise(projected_chain(seed), sigma)) > views.PROJECTED_FROM


@pytest.mark.parametrize("sigma", [0.0, 0.01])
def test_one_pair_rigid_by_accident_does_not_make_3d_motion_planar(sigma):
    # a body of 10 keypoints moving in 3-D with one bone that stays parallel to the image (a
    # shank in a side view): that pair's image distance is rigid, the rest of the scene is not
    x = (chain3d(8, t=150, seed=0) @ random_rotation(0).T)[..., :2]
    t = np.linspace(0, 1, len(x))[:, None]
    bone = x[:, :1] + np.stack([0.6 * np.cos(2 * t), 0.6 * np.sin(2 * t)], -1)
    scene = np.concatenate([x, bone], 1)
    assert excess(with_noise(scene, sigma)) > views.PROJECTED_FROM
    # while a planar mechanism with the same keypoints but one counts as planar
    planar = tilted_chain()
    assert excess(with_noise(planar, sigma)) < views.PROJECTED_FROM


def test_the_jitter_estimate_reads_the_noise_and_not_the_motion():
    x = tilted_chain()
    kp = torch.from_numpy(np.ascontiguousarray(x.swapaxes(0, 1))[None])
    seen = torch.ones(kp.shape[:3], dtype=torch.bool)
    clean = float(views.jitter_variance(kp, seen)[0])
    noisy = float(
        views.jitter_variance(
            kp
            + 0.01
            * torch.randn(kp.shape, dtype=kp.dtype, generator=torch.Generator().manual_seed(0)),
            seen,
        )[0]
    )
    assert clean < 1e-3 * 0.01**2
    assert noisy == pytest.approx(0.01**2, rel=0.15)


@pytest.mark.parametrize("sigma", [0.0, 0.03])
def test_a_planar_mechanism_in_3d_is_flat_and_3d_motion_is_not(sigma):
    flat = chain(4, t=120, seed=4)
    flat = np.concatenate([flat, np.zeros_like(flat[..., :1])], -1) @ random_rotation(5).T
    spatial = chain3d(4, t=120, seed=4)
    kp, mask = batch(with_noise(flat, sigma, 1), with_noise(spatial, sigma, 2))
    ratio = views.out_of_plane(kp, mask)
    assert ratio[0] < 0.5 * views.FLAT_BELOW < 2 * views.FLAT_BELOW < ratio[1]
    kp[0, 1, :10] = float("nan")  # missing positions are left out
    mask[1, 0] = False
    assert views.out_of_plane(kp, mask)[0] < 0.5 * views.FLAT_BELOW


def test_too_few_frames_or_missing_ones_count_as_planar_or_are_read_around():
    x = projected_chain()
    assert excess(x[:6]) == -np.inf  # too short to estimate the jitter: planar
    holes = x.copy()
    holes[::7, 1] = np.nan  # missing frames of one keypoint
    assert excess(holes) > views.PROJECTED_FROM


def tiny_config(**kw) -> RelationalConfig:
    return RelationalConfig(hidden=8, message_layers=1, spectral_bands=4, view="rectify", **kw)


def batch(*scenes: np.ndarray):
    kp = torch.from_numpy(np.stack([s.swapaxes(0, 1) for s in scenes]).astype(np.float32))
    return kp, torch.ones(kp.shape[:2], dtype=torch.bool)


def test_projected_scenes_go_through_the_second_weights_and_planar_ones_through_both():
    torch.manual_seed(0)
    joined = Relational(tiny_config(projected=True)).eval()
    plain = Relational(tiny_config()).eval()
    second = Relational(tiny_config()).eval()
    plain.load_state_dict({k: v for k, v in joined.state_dict().items() if "projected." not in k})
    with torch.no_grad():
        joined.projected.out.bias.fill_(50.0)  # the second weights: every pair linked
        second.load_state_dict(joined.projected.state_dict())
        planar = tilted_chain()[:, :5]
        projected = projected_chain()[:120]
        kp, mask = batch(planar, projected)
        out = joined(kp, mask)
        alone = plain(kp, mask)
        rectified = views.rectify_plane(kp, mask)
        both = 0.5 * (
            plain._plain_forward(rectified, mask) + second._plain_forward(rectified, mask)
        )
    k = kp.shape[1]
    off = ~torch.eye(k, dtype=torch.bool)
    # planar (a rigid part): the mean of both sets' logits
    assert torch.allclose(out[0], both[0], atol=1e-4)
    assert not torch.allclose(out[0], alone[0], atol=1e-2)
    assert (out[1][off] > 40).all()  # projected: the second alone
    assert not (alone[1][off] > 40).all()
    # where the second set says no to everything, the first's links stay at most SURE_MARGIN
    # below its own logits
    with torch.no_grad():
        joined.projected.out.bias.fill_(-50.0)
        out = joined(kp, mask)
        own = plain._plain_forward(rectified, mask)
    torch.testing.assert_close(out[0], own[0] - SURE_MARGIN, atol=1e-4, rtol=0)
    # a crowded scene (the edge list) keeps the first set's alone: one network's cost
    joined.sparse_from = plain.sparse_from = 2
    with torch.no_grad():
        assert torch.allclose(joined(kp[:1], mask[:1]), plain(kp[:1], mask[:1]), atol=1e-5)
    # 3-D input never goes to the second weights
    kp3 = torch.cat([kp, torch.zeros_like(kp[..., :1])], -1)
    with torch.no_grad():
        assert torch.allclose(joined(kp3, mask), plain(kp3, mask), atol=1e-5)


def test_3d_scenes_go_through_the_spatial_weights_but_planar_mechanisms_and_no_2d_scene_do():
    from structure_learning.data.synthetic import random_walks_scene

    torch.manual_seed(0)
    joined = Relational(tiny_config(projected=True, spatial=True)).eval()
    two = Relational(tiny_config(projected=True)).eval()
    two.load_state_dict({k: v for k, v in joined.state_dict().items() if "spatial." not in k})
    with torch.no_grad():
        joined.spatial.out.bias.fill_(50.0)  # the 3-D weights: every pair linked
        kp, mask = batch(tilted_chain()[:, :5], projected_chain()[:120])
        assert torch.allclose(joined(kp, mask), two(kp, mask), atol=1e-5)
        walks = random_walks_scene(k=5, t=120, dim=3, seed=1)[0]
        flat = chain(4, t=120, seed=2)  # a planar chain, turned in 3-D
        flat = np.concatenate([flat, np.zeros_like(flat[..., :1])], -1) @ random_rotation(3).T
        kp3, mask3 = batch(flat, chain3d(4, t=120, seed=2), walks)
        off = ~torch.eye(kp3.shape[1], dtype=torch.bool)
        out, alone = joined(kp3, mask3), two(kp3, mask3)
        assert torch.allclose(out[0], alone[0], atol=1e-5)  # planar and rigid: the first weights
        for n in (1, 2):  # a chain moving in 3-D, independent movers: the spatial weights
            assert (out[n][off] > 40).all() and not (alone[n][off] > 40).all()
    with pytest.raises(RuntimeError, match="join"):
        Relational(tiny_config(spatial=True)).train()(kp3, mask3)


def test_a_joined_model_is_not_trained_and_needs_the_rectification():
    net = Relational(tiny_config(projected=True))
    kp, mask = batch(tilted_chain())
    with pytest.raises(RuntimeError, match="join"):
        net.train()(kp, mask)
    with pytest.raises(ValueError, match="rectify"):
        RelationalConfig(projected=True, view="plane")


def packaged_relational(path, seed: int, **kw):
    torch.manual_seed(seed)
    cfg = tiny_config()
    kwargs = {f: getattr(cfg, f) for f in cfg.__dataclass_fields__}
    kwargs.update(kw)
    kwargs["prediction_lags"] = list(kwargs["prediction_lags"])
    net = Relational(RelationalConfig(**kwargs))
    model = PackagedModel(
        model="relational",
        model_kwargs=kwargs,
        feature_config={},
        state_dict=net.state_dict(),
        input={"n_frames": 120, "k_max": None},
        train_command=f"tiny {seed}",
    )
    save_packaged(model, path)
    return path


def test_join_writes_one_file_that_loads_safely_and_predicts(tmp_path):
    a = packaged_relational(tmp_path / "planar.pt", 0)
    b = packaged_relational(tmp_path / "projected.pt", 1)
    out, _ = join_projected(a, b, tmp_path / "joined.pt")
    joined = load_packaged(out)
    assert joined.model_kwargs["projected"] is True
    assert joined.card["projected"]["train_command"] == "tiny 1"
    second = load_packaged(b).state_dict
    assert all(torch.equal(joined.state_dict[f"projected.{k}"], v) for k, v in second.items())
    p = predictor_from_packaged(joined).probabilities([tilted_chain(), projected_chain()[:120]])
    assert [q.shape for q in p] == [(5, 5), (5, 5)]
    assert all(np.isfinite(q).all() for q in p)


def test_join_with_spatial_weights_keeps_all_three_sets(tmp_path, capsys):
    a = packaged_relational(tmp_path / "planar.pt", 0)
    b = packaged_relational(tmp_path / "projected.pt", 1)
    c = packaged_relational(tmp_path / "spatial.pt", 2)
    out = tmp_path / "joined.pt"
    assert cli(["join", str(a), str(b), "--spatial", str(c), "--out", str(out)]) == 0
    joined = load_packaged(out)
    assert joined.model_kwargs["projected"] is True and joined.model_kwargs["spatial"] is True
    assert joined.card["spatial"]["train_command"] == "tiny 2"
    for prefix, part in (("", a), ("projected.", b), ("spatial.", c)):
        for k, v in load_packaged(part).state_dict.items():
            assert torch.equal(joined.state_dict[prefix + k], v)
    wide = packaged_relational(tmp_path / "wide.pt", 3, hidden=16)
    with pytest.raises(ModelFileError, match="differ in hidden"):
        join_projected(a, b, tmp_path / "x.pt", spatial=wide)
    with pytest.raises(ModelFileError, match="joined already"):
        join_projected(a, b, tmp_path / "x.pt", spatial=out)
    p = predictor_from_packaged(joined).probabilities([chain3d(4, t=120, seed=1)])
    assert p[0].shape == (5, 5) and np.isfinite(p[0]).all()


def test_join_refuses_files_it_cannot_join(tmp_path, tiny_packaged, capsys):
    a = packaged_relational(tmp_path / "planar.pt", 0)
    wide = packaged_relational(tmp_path / "wide.pt", 1, hidden=16)
    plane = packaged_relational(tmp_path / "plane.pt", 1, view="plane")
    for other, words in [
        (wide, "differ in hidden"),
        (plane, "view 'plane'"),
        (tiny_packaged, "join takes relational files"),
    ]:
        with pytest.raises(ModelFileError, match=words):
            join_projected(a, other, tmp_path / "x.pt")
    joined, _ = join_projected(a, a, tmp_path / "j.pt")
    with pytest.raises(ModelFileError, match="joined already"):
        join_projected(joined, a, tmp_path / "x.pt")
    assert cli(["join", str(a), str(tiny_packaged), "--out", str(tmp_path / "x.pt")]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "relational" in err
    assert not (tmp_path / "x.pt").exists()


def test_the_default_model_reads_3d_chains_through_one_camera():
    """The shipped file holds projected weights, and they get at most two pairs of these six
    chains wrong (the shipped ones miss a link of seeds 2 and 5, the projected weights of
    bodies whose trunks always bend none; the planar weights alone get one pair of seed 4
    wrong, the projected weights trained without sliding spatial arms missed four links)."""
    from structure_learning import infer_structure
    from structure_learning.data.synthetic import chain_adjacency
    from structure_learning.inference.predictor import load_predictor

    assert load_predictor().network.projected is not None
    truth = chain_adjacency(4)
    wrong = 0
    for seed in range(6):
        found = infer_structure(projected_chain(seed)).adjacency
        wrong += int((found != truth).sum()) // 2
    assert wrong <= 2
