from pathlib import Path

import numpy as np
import pytest

from structure_learning import features as F


def Literal(**kw) -> F.FeatureConfig:
    """The thesis' literal reading (each signal scaled to [0, 1] on its own, every 4th frame),
    over which these tests check the feature code; the defaults are the recipe's (the last test)."""
    return F.FeatureConfig(**{"scaling": "signal", "range": (0.0, 1.0), "stride": 4, **kw})


def test_sine_psd_peaks_at_its_frequency():
    t = np.arange(200)
    kp = np.zeros((200, 2, 2))
    kp[:, 0, 0] = np.sin(2 * np.pi * 0.1 * t)  # 0.1 cycles per frame
    kp[:, 0, 1] = np.cos(2 * np.pi * 0.25 * t)
    kp[:, 1] = np.random.default_rng(0).normal(size=(200, 2))
    cfg = Literal()
    freqs, _ = F.welch_psd(kp[None], cfg, axis=1)
    psd = F.keypoint_features(kp, cfg)["psd"]
    assert psd.shape == (2, 30, 2)  # default nperseg gives 30 bins at T = 200
    assert freqs[np.argmax(psd[0, :, 0])] == pytest.approx(0.1, abs=freqs[1])  # within one bin
    assert freqs[np.argmax(psd[0, :, 1])] == pytest.approx(0.25, abs=freqs[1])  # within one bin
    assert psd.max() == 1.0 and psd.min() == 0.0


def test_jerk_is_numpy_gradient_of_a_quadratic():
    t = np.arange(6.0)
    x = (t**2)[None, :, None]  # [1, T, 1]
    # central differences inside (2t exactly), one-sided at the ends
    assert F.jerk(x, 1, axis=1).ravel().tolist() == [1, 2, 4, 6, 8, 9]
    assert F.jerk(x, 2, axis=1).ravel().tolist() == [1, 1.5, 2, 2, 1.5, 1]


def test_features_scaled_per_signal_and_padding_is_zero():
    rng = np.random.default_rng(1)
    kp = rng.normal(size=(2, 40, 4, 2)).astype(np.float32)
    kp[0, :, 3] = np.nan  # episode 0 has 3 keypoints
    out = F.episode_features(kp, np.array([3, 4]), Literal(nperseg=16, stride=1))
    assert out["xy"].shape == (2, 4, 40, 2) and out["psd"].shape == (2, 4, 9, 2)
    for name in ("xy", "jerk", "psd"):
        x = out[name]
        assert np.all(x[0, 3] == 0) and not np.isnan(x).any()
        assert np.allclose(x[1].min(axis=1), 0) and np.allclose(x[1].max(axis=1), 1)
    # hand-computed: min-max of the raw x coordinate of keypoint 0
    raw = kp[1, :, 0, 0].astype(np.float64)
    expect = (raw - raw.min()) / (raw.max() - raw.min())
    assert np.allclose(out["xy"][1, 0, :, 0], expect, atol=1e-6)


def test_episode_scaling_keeps_the_geometry_between_keypoints():
    t = np.linspace(0, 1, 40)
    kp = np.zeros((40, 2, 2))
    kp[:, 0, 0] = t
    kp[:, 1, 0] = 2 * t + 1
    xy = F.keypoint_features(kp, Literal(nperseg=16, scaling="episode", stride=1))["xy"]
    assert xy.max() == pytest.approx(1.0) and xy.min() == pytest.approx(0.0)
    # keypoint 1 stays twice as fast as keypoint 0 (per-signal scaling would equalise them)
    assert np.ptp(xy[1, :, 0]) == pytest.approx(2 * np.ptp(xy[0, :, 0]))


def test_stride_keeps_every_nth_frame_after_the_gradient():
    t = np.arange(40.0)
    kp = np.stack([t**2, np.sin(t)], -1)[:, None, :]  # [T, 1, 2]
    full = F.keypoint_features(kp, Literal(nperseg=16, stride=1))
    every4 = F.keypoint_features(kp, Literal(nperseg=16, stride=4))
    assert every4["xy"].shape == (1, 10, 2) and every4["psd"].shape == full["psd"].shape
    assert np.array_equal(every4["psd"], full["psd"])  # the PSD sees every frame
    # the gradient of t^2 is taken at the full rate: 2t inside, 1 at t = 0
    raw = F.jerk(kp[None].transpose(0, 2, 1, 3), 1, axis=2)[0, 0, ::4, 0]
    assert raw[0] == 1.0 and raw[1] == 8.0


def test_bad_feature_settings():
    with pytest.raises(ValueError, match="longer than the episodes"):
        F.keypoint_features(np.zeros((20, 2, 2)), Literal(nperseg=58))
    with pytest.raises(ValueError, match="scaling"):
        Literal(scaling="bogus")
    with pytest.raises(ValueError, match="unknown feature settings"):
        F.feature_config({"npersegg": 3})


def test_features_are_cached_by_content_and_config(tmp_path):
    F.clear_memory_cache()
    kp = np.random.default_rng(2).normal(size=(3, 32, 3, 2))
    n = np.array([3, 3, 2])
    kp[2, :, 2] = np.nan
    cfg = Literal(nperseg=16, cache="file")
    path = tmp_path / "d.h5"
    a = F.cached_episode_features(kp, n, cfg, path)
    assert F.cached_episode_features(kp, n, cfg, path) is a  # memory hit
    files = list(tmp_path.glob("d.h5.features-*.npz"))
    assert len(files) == 1
    F.clear_memory_cache()
    b = F.cached_episode_features(kp, n, cfg, path)  # from the file
    assert all(np.array_equal(a[k], b[k]) for k in a)
    c = F.cached_episode_features(kp, n, Literal(nperseg=8, cache="file"), path)
    assert c["psd"].shape[2] == 5 and len(list(tmp_path.glob("*.npz"))) == 2


def _rigid_pair_and_free_keypoint(t: int = 64) -> np.ndarray:
    """[T, 3, 2]: keypoints 0 and 1 on one turning rigid link of length 0.3, keypoint 2 on
    its own path across the scene."""
    a = np.linspace(0, 3, t)
    kp = np.zeros((t, 3, 2))
    kp[:, 0] = np.stack([0.2 * a, 0.1 * np.sin(a)], -1)
    kp[:, 1] = kp[:, 0] + 0.3 * np.stack([np.cos(2 * a), np.sin(2 * a)], -1)
    kp[:, 2] = np.stack([2 - a, 0.5 * np.cos(a)], -1)
    return kp


def _distance_cv(xy: np.ndarray, i: int, j: int) -> float:
    d = np.linalg.norm(xy[i] - xy[j], axis=-1)
    return float(d.std() / d.mean())


def test_default_scaling_keeps_a_rigid_link_rigid():
    """The trainer's default features keep the relative geometry of the keypoints: a link's
    scaled length stays constant. Per-signal scaling (the first default) bent it, which left the
    pair models nothing but correlations to learn from."""
    from hydra import compose, initialize_config_dir

    conf_dir = Path(__file__).resolve().parents[2] / "conf"
    with initialize_config_dir(config_dir=str(conf_dir), version_base="1.3"):
        cfg = compose("train", overrides=["features.nperseg=16"])
    config = F.feature_config(dict(cfg.features))
    kp = _rigid_pair_and_free_keypoint()
    if config.scaling == "dataset":  # fitted on these keypoints, as training fits its part
        ranges = F.fit_ranges(kp[None], None, config)
        config = F.feature_config({**dict(cfg.features), "fitted_ranges": ranges})
    xy = F.keypoint_features(kp, config)["xy"]
    assert _distance_cv(xy, 0, 1) < 1e-5 < 0.1 < _distance_cv(xy, 0, 2)
    bent = F.keypoint_features(kp, Literal(nperseg=16, scaling="signal"))["xy"]
    assert _distance_cv(bent, 0, 1) > 0.05


def test_range_sets_the_bounds_of_every_scaled_signal():
    kp = _rigid_pair_and_free_keypoint()
    for scaling in ("signal", "episode"):
        out = F.keypoint_features(kp, Literal(nperseg=16, scaling=scaling, range=(-1, 1)))
        for name in F.FEATURE_NAMES:
            assert out[name].min() == pytest.approx(-1) and out[name].max() == pytest.approx(1)
    unit = F.keypoint_features(kp, Literal(nperseg=16, scaling="episode"))["xy"]
    centred = F.keypoint_features(kp, Literal(nperseg=16, scaling="episode", range=[-1, 1]))
    assert np.allclose(centred["xy"], 2 * unit - 1, atol=1e-6)
    with pytest.raises(ValueError, match="range"):
        Literal(range=(1, 0))


def test_dataset_scaling_keeps_a_links_length_across_episodes():
    """One fixed range for every episode: the same link is as long, scaled, in a small scene
    as in one twice as wide (per-episode scaling makes it half as long in the wide one)."""
    small = _rigid_pair_and_free_keypoint()
    wide = small.copy()
    wide[:, 2] *= 2  # the free keypoint ranges twice as far
    both = np.stack([small, wide])
    config = Literal(nperseg=16, stride=1, scaling="dataset", range=(-1, 1))
    with pytest.raises(ValueError, match="fitted"):
        F.episode_features(both, None, config)
    ranges = F.fit_ranges(both, None, config)
    assert ranges["xy"] == [pytest.approx(both.min()), pytest.approx(both.max())]
    xy = F.episode_features(
        both, None, F.FeatureConfig(**{**vars(config), "fitted_ranges": ranges})
    )["xy"]
    length = [np.linalg.norm(x[0] - x[1], axis=-1).mean() for x in xy]
    assert length[0] == pytest.approx(length[1], rel=1e-6)
    xy = F.episode_features(both, None, Literal(nperseg=16, scaling="episode"))["xy"]
    length = [np.linalg.norm(x[0] - x[1], axis=-1).mean() for x in xy]
    assert length[1] < 0.75 * length[0]
    with pytest.raises(ValueError, match="fitted_ranges"):
        F.FeatureConfig(scaling="dataset", fitted_ranges={"xy": [0, 1]})


def test_the_defaults_are_the_recipe():
    """One range per signal fitted on the training part, centred on zero, every 8th frame."""
    cfg = F.FeatureConfig()
    assert (cfg.scaling, cfg.range, cfg.stride, cfg.nperseg) == ("dataset", (-1.0, 1.0), 8, 58)
