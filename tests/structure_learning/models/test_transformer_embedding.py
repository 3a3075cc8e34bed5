"""The transformer's keypoint embedding (`model.net.embed`) and the recipe that uses it."""

import pytest
import torch
from helpers.configs import CONF_DIR
from hydra import compose, initialize_config_dir

from structure_learning.models import build_model
from structure_learning.models.blocks import KeypointBranches

SMALL = dict(hidden=8, d_model=16, feedforward=16, head_dim=8, heads=2)


def _inputs(k=5, t=24, f=9, seed=0):
    g = torch.Generator().manual_seed(seed)
    return (
        torch.rand(2, k, t, 2, generator=g),
        torch.rand(2, k, t, 2, generator=g),
        torch.rand(2, k, f, 2, generator=g),
    )


def test_sequence_embedding_keeps_every_step_and_bin():
    """Each step's block of the embedding is the LSTM's output at that step: a change at the
    last step leaves every earlier block as it was and changes the last one."""
    torch.manual_seed(0)
    emb = KeypointBranches(hidden=8, layers=1, dropout=0.0, steps=24, bins=9).eval()
    xy, jerk, psd = _inputs()
    ref = emb(xy, jerk, psd)
    assert ref.shape == (2, 5, 8 * (24 + 9))
    xy2 = xy.clone()
    xy2[:, :, -1] += 1.0
    out = emb(xy2, jerk, psd)
    time_ref, time_out = (
        ref[..., : 8 * 24].reshape(2, 5, 24, 8),
        out[..., : 8 * 24].reshape(2, 5, 24, 8),
    )
    assert torch.equal(time_out[:, :, :-1], time_ref[:, :, :-1])
    assert not torch.allclose(time_out[:, :, -1], time_ref[:, :, -1])
    assert torch.equal(out[..., 8 * 24 :], ref[..., 8 * 24 :])  # the PSD branch did not move


def test_sequence_embedding_reads_other_clip_lengths_at_the_same_size():
    torch.manual_seed(0)
    net = build_model("transformer", embed="sequence", steps=12, bins=5, **SMALL).eval()
    mask = torch.ones(2, 5, dtype=torch.bool)
    for t, f in ((12, 5), (24, 9), (7, 3)):
        logits = net(*_inputs(t=t, f=f), mask)
        assert logits.shape == (2, 5, 5) and torch.isfinite(logits).all()


@pytest.mark.parametrize("bad", [{"embed": "mean"}, {"steps": 0}, {"head_scale": 0.0}])
def test_transformer_settings_are_checked_in_one_line(bad):
    with pytest.raises(ValueError) as err:
        build_model("transformer", **bad)
    assert "model.net." in str(err.value) and "\n" not in str(err.value)


def test_head_scale_sets_the_initial_scale_of_the_logits():
    net = build_model("transformer", head_scale=20.0, **SMALL)
    assert net.head.log_scale.exp().item() == pytest.approx(20.0)


def test_the_transformer_recipe():
    """What moved the transformer (docs/results.md, "The transformer's embedding"): the LSTM
    branches' outputs at every step, a head that starts at scale 10, keypoints left out of the
    training scenes; undoing one of them fails here."""
    with initialize_config_dir(config_dir=str(CONF_DIR), version_base="1.3"):
        cfg = compose("train", overrides=["model=transformer"])
    net = cfg.model.net
    assert (net.embed, net.steps, net.bins, net.head_scale) == ("sequence", 25, 30, 10.0)
    assert cfg.model.remove == 0.2
    # 25 steps are the x-y and jerk signals at the shared stride, 30 bins the Welch PSD
    assert 200 // cfg.features.stride == net.steps
    assert cfg.features.nperseg // 2 + 1 == net.bins


def test_two_arm_scenes_start_the_head_at_scale_5():
    """Table 5.3 starts the head at scale 5 (docs/results.md, "The transformer's embedding"):
    from 10, two-arm scenes sat at the all-linked start for 30 epochs and scored 9 points lower."""
    with initialize_config_dir(config_dir=str(CONF_DIR), version_base="1.3"):
        cfg = compose("train", overrides=["experiment=table_5_3"])
    assert cfg.model.name == "transformer"
    net = cfg.model.net
    assert (net.embed, net.head_scale, cfg.model.remove) == ("sequence", 5.0, 0.2)
