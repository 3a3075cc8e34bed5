"""The transformer's keypoint embedding (every step of its LSTM branches) and its recipe."""

import pytest
import torch
from helpers.configs import CONF_DIR
from hydra import compose, initialize_config_dir

from structure_learning.models import build_model
from structure_learning.models.blocks import KeypointBranches
from structure_learning.models.transformer import HEAD_SCALE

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
    net = build_model("transformer", steps=12, bins=5, **SMALL).eval()
    mask = torch.ones(2, 5, dtype=torch.bool)
    for t, f in ((12, 5), (24, 9), (7, 3)):
        logits = net(*_inputs(t=t, f=f), mask)
        assert logits.shape == (2, 5, 5) and torch.isfinite(logits).all()


@pytest.mark.parametrize("bad", [{"steps": 0}, {"bins": 0}])
def test_transformer_settings_are_checked_in_one_line(bad):
    with pytest.raises(ValueError) as err:
        build_model("transformer", **bad)
    assert "model.net." in str(err.value) and "\n" not in str(err.value)


def test_the_head_starts_at_its_scale():
    net = build_model("transformer", **SMALL)
    assert net.head.log_scale.exp().item() == pytest.approx(HEAD_SCALE)


def _scene(seed, b=4, k=8, t=25, f=30):
    """Inputs like a scene's scaled signals: keypoints near each other on one path, jerk and
    log PSD about one level."""
    g = torch.Generator().manual_seed(seed)
    path = torch.cumsum(0.05 * torch.randn(b, 1, t, 2, generator=g), 2)
    xy = path + 0.3 * torch.rand(b, k, 1, 2, generator=g)
    xy = xy + 0.05 * torch.randn(b, k, t, 2, generator=g)
    jerk = 0.3 + 0.06 * torch.randn(b, k, t, 2, generator=g)
    psd = -0.35 + 0.45 * torch.rand(b, k, f, 2, generator=g)
    return xy, jerk, psd, torch.ones(b, k, dtype=torch.bool)


def _start_spread(seed, normed: bool):
    """The spread of the untrained network's logits over a scene's pairs (mean over scenes),
    with its embedding norm or without it."""
    torch.manual_seed(seed)
    net = build_model("transformer").eval()
    if not normed:
        net.embed_norm = torch.nn.Identity()
    with torch.no_grad():
        logits = net(*_scene(seed))
    iu = torch.triu_indices(8, 8, 1)
    return float(logits[:, iu[0], iu[1]].std(1).mean())


@pytest.mark.parametrize("seed", range(3))
def test_the_embedding_norm_keeps_a_scenes_keypoints_apart_at_the_start(seed):
    """The all-linked start: at the projection's
    own scale the untrained encoder gives every keypoint of a scene nearly one vector, so every
    pair starts at the same logit; layer-normed embeddings start apart (about 100 times the
    spread), and the head has something to learn from in the first epoch."""
    plain, normed = _start_spread(seed, False), _start_spread(seed, True)
    assert plain < 1e-3
    assert normed > 20 * plain


def test_the_transformer_recipe():
    """What moved the transformer (docs/results.md, "What each choice did"): the LSTM branches'
    outputs at every step, keypoints left out of the training scenes, the PSD on a log scale,
    turned and mirrored copies of the training scenes, the default trainer; undoing one of them
    fails here."""
    with initialize_config_dir(config_dir=str(CONF_DIR), version_base="1.3"):
        cfg = compose("train", overrides=["model=transformer"])
    net = cfg.model.net
    assert (net.steps, net.bins) == (25, 30) and cfg.model.features.log_psd is True
    assert cfg.augment.remove == 0.2 and cfg.augment.copies == 3
    assert cfg.trainer.max_epochs == 60
    # 25 steps are the x-y and jerk signals at the shared stride, 30 bins the Welch PSD
    assert 200 // cfg.features.stride == net.steps
    assert cfg.features.nperseg // 2 + 1 == net.bins


def test_two_arm_scenes_train_the_transformer_of_the_recipe():
    """Table 5.3 trains the recipe's transformer, as Tables 5.1 and 5.2 do."""
    with initialize_config_dir(config_dir=str(CONF_DIR), version_base="1.3"):
        table = compose("train", overrides=["experiment=table_5_3"])
        plain = compose("train", overrides=["model=transformer"])
    assert table.model.name == "transformer"
    assert table.model == plain.model and table.augment == plain.augment
    assert table.trainer == plain.trainer
