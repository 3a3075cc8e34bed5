import pytest
import torch

from structure_learning.models import (
    MODEL_INPUTS,
    MODEL_LEVEL,
    MODELS,
    build_model,
    register_model,
)
from structure_learning.models.lstm_baseline import LSTMBaseline, LSTMBaselineConfig

B, K, T, NF = 3, 6, 24, 9


def _pair_inputs():
    g = torch.Generator().manual_seed(0)
    return {
        "xy": torch.rand(B, 2, T, 2, generator=g),
        "jerk": torch.rand(B, 2, T, 2, generator=g),
        "psd": torch.rand(B, 2, NF, 2, generator=g),
        "ctx_xy": torch.rand(2, K, T, 2, generator=g),
        "ctx_jerk": torch.rand(2, K, T, 2, generator=g),
        "ctx_psd": torch.rand(2, K, NF, 2, generator=g),
        "ctx_valid": torch.tensor([[1, 1, 1, 1, 0, 0], [1, 1, 1, 1, 1, 1]], dtype=torch.bool),
        "ctx_index": torch.tensor([0, 1, 1]),
        "i": torch.tensor([0, 1, 2]),
        "j": torch.tensor([3, 4, 5]),
    }


def _small(name, **extra):
    kw = {"hidden": 8, **extra}
    if name == "lstm_context":
        kw.update(k_max=8, context_hidden=4)
    if name == "transformer":
        kw.update(d_model=16, feedforward=16, head_dim=8, heads=2)
    torch.manual_seed(0)
    return build_model(name, **kw).eval()


def test_registry():
    assert set(MODELS) == {
        "lstm_baseline",
        "lstm_jerk",
        "lstm_freq_jerk",
        "lstm_context",
        "transformer",
        "relational",
    }
    assert MODEL_LEVEL["transformer"] == "object"
    assert MODEL_LEVEL["relational"] == "object"
    assert {MODEL_LEVEL[n] for n in MODELS if n not in ("transformer", "relational")} == {"pair"}
    with pytest.raises(ValueError, match="has no setting"):
        build_model("lstm_baseline", hiddn=3)
    with pytest.raises(ValueError, match="unknown model"):
        build_model("gpt")
    register_model("tiny_baseline", LSTMBaseline, LSTMBaselineConfig)
    try:
        assert MODEL_LEVEL["tiny_baseline"] == "pair"
        assert build_model("tiny_baseline", hidden=4).config.hidden == 4
    finally:
        for table in (MODELS, MODEL_LEVEL, MODEL_INPUTS):
            table.pop("tiny_baseline")


@pytest.mark.parametrize("name", [n for n in MODELS if MODEL_LEVEL[n] == "pair"])
def test_pair_models_give_one_logit_per_pair(name):
    x = _pair_inputs()
    logits = _small(name)(*(x[k] for k in MODEL_INPUTS[name]))
    assert logits.shape == (B,) and torch.isfinite(logits).all()


def test_lstm_context_ignores_masked_neighbours():
    net = _small("lstm_context")
    x = _pair_inputs()
    ref = net(*(x[k] for k in MODEL_INPUTS["lstm_context"]))
    y = dict(x)
    y["ctx_xy"] = x["ctx_xy"].clone()
    y["ctx_xy"][0, 4:] = 7.0  # padding of episode 0
    y["ctx_xy"][1, 5] = -3.0  # keypoint 5 of episode 1
    out = net(*(y[k] for k in MODEL_INPUTS["lstm_context"]))
    assert torch.allclose(out[0], ref[0])  # padding is no neighbour
    assert not torch.allclose(out[1], ref[1])  # ... but keypoint 5 is one of the second pair


def test_lstm_context_nearest_slots_do_not_depend_on_the_keypoint_order():
    """Each pair's neighbours fill the slots nearest first, so the logits of the same pairs do
    not change when the episode's keypoints come in another order."""
    net = _small("lstm_context")
    x = _pair_inputs()
    ref = net(*(x[k] for k in MODEL_INPUTS["lstm_context"]))
    perm = torch.tensor([5, 3, 0, 4, 1, 2])  # episode 1 (6 valid keypoints) reordered
    inverse = torch.argsort(perm)  # new index of each old keypoint
    y = dict(x)
    for name in ("ctx_xy", "ctx_jerk", "ctx_psd"):
        y[name] = x[name].clone()
        y[name][1] = x[name][1][perm]
    y["i"] = torch.where(x["ctx_index"] == 1, inverse[x["i"]], x["i"])
    y["j"] = torch.where(x["ctx_index"] == 1, inverse[x["j"]], x["j"])
    out = net(*(y[k] for k in MODEL_INPUTS["lstm_context"]))
    assert torch.allclose(out[0], ref[0])  # episode 0 untouched
    assert torch.allclose(out[1:], ref[1:], atol=1e-6)


def test_lstm_context_nearest_slots_put_the_nearest_neighbour_first():
    # keypoints on a line at 0, 1, 2, 3 (pair 0-1): neighbours 2 (sum 2 + 1) before 3 (3 + 2)
    pos = torch.tensor([0.0, 1.0, 3.0, 2.0])
    ctx_xy = torch.stack([pos, torch.zeros(4)], -1)[None, :, None].expand(1, 4, 5, 2)
    mask = torch.tensor([[False, False, True, True]])
    from structure_learning.models.lstm_context import LSTMContext

    order = LSTMContext._nearest_first(
        ctx_xy, torch.tensor([0]), torch.tensor([0]), torch.tensor([1]), mask
    )
    assert order.tolist() == [[3, 2, 0, 1]]
    with pytest.raises(ValueError, match="nearest must be 1 to k_max"):
        _small("lstm_context", nearest=9)


def test_lstm_context_nearest_keeps_only_the_nearest_neighbours():
    """nearest=2: a pair's logit reads its two nearest neighbours only,
    so moving the others' signals (not their positions' order) changes nothing."""
    net = _small("lstm_context", nearest=2)
    x = _pair_inputs()
    x["ctx_xy"] = torch.arange(6.0)[None, :, None, None].expand(2, 6, T, 2).clone()  # on a line
    x["i"], x["j"] = torch.tensor([0, 0, 2]), torch.tensor([1, 1, 3])
    ref = net(*(x[k] for k in MODEL_INPUTS["lstm_context"]))
    y = dict(x)
    y["ctx_jerk"] = x["ctx_jerk"].clone()
    y["ctx_jerk"][:, 5] += 1.0  # keypoint 5: never among the two nearest of 0-1 or 2-3
    assert torch.allclose(net(*(y[k] for k in MODEL_INPUTS["lstm_context"])), ref)
    y["ctx_jerk"][1, 4] += 1.0  # keypoint 4: among the two nearest of 2-3 (with 1), not of 0-1
    out = net(*(y[k] for k in MODEL_INPUTS["lstm_context"]))
    assert torch.allclose(out[:2], ref[:2]) and not torch.allclose(out[2], ref[2])


def test_lstm_context_with_the_nearest_few_takes_more_keypoints_than_its_slots():
    g = torch.Generator().manual_seed(2)
    k = 12  # more than the 8 slots of _small
    x = {
        "xy": torch.rand(2, 2, T, 2, generator=g),
        "jerk": torch.rand(2, 2, T, 2, generator=g),
        "psd": torch.rand(2, 2, NF, 2, generator=g),
        "ctx_xy": torch.rand(1, k, T, 2, generator=g),
        "ctx_jerk": torch.rand(1, k, T, 2, generator=g),
        "ctx_psd": torch.rand(1, k, NF, 2, generator=g),
        "ctx_valid": torch.ones(1, k, dtype=torch.bool),
        "ctx_index": torch.tensor([0, 0]),
        "i": torch.tensor([0, 3]),
        "j": torch.tensor([11, 7]),
    }
    out = _small("lstm_context", nearest=4)(*(x[n] for n in MODEL_INPUTS["lstm_context"]))
    assert out.shape == (2,) and torch.isfinite(out).all()


def test_lstm_context_in_the_pair_frame_reads_the_neighbours_from_the_pair():
    """The slotted neighbours' x-y and jerk enter the shared time branch from the target pair's
    midpoint, so moving the whole scene (pair and neighbours alike) leaves every neighbour
    embedding as it was; in the scene's own frame it would move them."""
    net = _small("lstm_context", nearest=3)
    x = _pair_inputs()
    order = torch.tensor([[2, 3, 4], [0, 2, 3], [0, 1, 4]])
    shift = torch.tensor([0.3, -0.2])

    def embed(xy, ctx_xy, jerk, ctx_jerk):
        return net._from_pair(xy, jerk, ctx_xy, ctx_jerk, x["ctx_psd"], x["ctx_index"], order)

    ref = embed(x["xy"], x["ctx_xy"], x["jerk"], x["ctx_jerk"])
    moved = embed(x["xy"] + shift, x["ctx_xy"] + shift, x["jerk"] + shift, x["ctx_jerk"] + shift)
    assert ref.shape == (B, 3, net.keypoint.out_features)
    assert torch.allclose(moved, ref, atol=1e-6)
    scene = net.keypoint(x["ctx_xy"], x["ctx_jerk"], x["ctx_psd"])
    assert not torch.allclose(net.keypoint(x["ctx_xy"] + shift, x["ctx_jerk"], x["ctx_psd"]), scene)
    # the neighbour's own PSD: the frequency half is the scene frame's
    half = net.keypoint.time.out_features
    rows = x["ctx_index"][:, None]
    assert torch.allclose(ref[..., half:], scene[rows, order][..., half:])
    logits = net(*(x[k] for k in MODEL_INPUTS["lstm_context"]))
    assert logits.shape == (B,) and torch.isfinite(logits).all()


def _object_inputs(k=K, n_valid=(4, 6, 5)):
    g = torch.Generator().manual_seed(1)
    mask = torch.arange(k)[None, :] < torch.tensor(n_valid)[:, None]
    x = {
        "xy": torch.rand(len(n_valid), k, T, 2, generator=g),
        "jerk": torch.rand(len(n_valid), k, T, 2, generator=g),
        "psd": torch.rand(len(n_valid), k, NF, 2, generator=g),
    }
    x = {n: v * mask[:, :, None, None] for n, v in x.items()}  # padding is zero, like the data
    x["mask"] = mask
    return x


def _run(net, x):
    return net(x["xy"], x["jerk"], x["psd"], x["mask"])


def test_transformer_is_symmetric():
    logits = _run(_small("transformer"), _object_inputs())
    assert logits.shape == (B, K, K)
    assert torch.equal(logits, logits.transpose(1, 2))


def test_transformer_is_permutation_equivariant():
    net = _small("transformer")
    x = _object_inputs(n_valid=(6, 6, 6))
    perm = torch.tensor([3, 0, 5, 1, 4, 2])
    y = {n: v[:, perm] for n, v in x.items()}
    ref, out = _run(net, x), _run(net, y)
    assert torch.allclose(out, ref[:, perm][:, :, perm], atol=1e-5)
    # and the model is not trivially constant
    assert ref.std() > 1e-4


def test_transformer_is_padding_invariant():
    net = _small("transformer")
    x = _object_inputs(n_valid=(4, 6, 5))
    ref = _run(net, x)
    big = {n: torch.cat([v, torch.zeros_like(v[:, :3])], 1) for n, v in x.items()}  # K 6 -> 9
    big["xy"][:, 6:] = 5.0  # whatever sits in padded slots must not matter
    out = _run(net, big)
    for b, n in enumerate((4, 6, 5)):
        assert torch.allclose(out[b, :n, :n], ref[b, :n, :n], atol=1e-5)
    # garbage in the padded keypoints of episode 0 (slots 4, 5) changes nothing either
    y = dict(x)
    y["psd"] = x["psd"].clone()
    y["psd"][0, 4:] = 9.0
    assert torch.allclose(_run(net, y)[0, :4, :4], ref[0, :4, :4], atol=1e-5)


def test_transformer_without_encoder_layers_reads_each_pair_alone():
    """encoder_layers=0 (the ablation of the attention): a pair's logit depends on its two
    keypoints only; with the encoder, on the other keypoints too."""
    x = _object_inputs(n_valid=(6, 6, 6))
    y = {n: v.clone() for n, v in x.items()}
    y["xy"][:, 5] += 0.5  # another keypoint moves
    torch.manual_seed(0)
    bare = build_model("transformer", hidden=8, d_model=16, head_dim=8, encoder_layers=0).eval()
    assert bare.encoder is None
    assert torch.allclose(_run(bare, x)[:, :5, :5], _run(bare, y)[:, :5, :5], atol=1e-6)
    full = _small("transformer")
    assert not torch.allclose(_run(full, x)[:, :5, :5], _run(full, y)[:, :5, :5], atol=1e-4)


def test_the_registry_says_what_each_model_reads():
    from structure_learning.models import (
        PHYSICS_MODELS,
        is_physics,
        needs_context,
        reads_features,
        reads_positions_only,
    )

    assert set(PHYSICS_MODELS) == {"rigidity", "rigidity_tree"}
    assert all(is_physics(n) and reads_positions_only(n) for n in PHYSICS_MODELS)
    assert not any(is_physics(n) for n in MODELS)
    assert reads_positions_only("relational") and not reads_features("relational")
    thesis = ("lstm_baseline", "lstm_jerk", "lstm_freq_jerk", "lstm_context", "transformer")
    assert all(reads_features(n) for n in thesis)
    assert [n for n in MODELS if needs_context(n)] == ["lstm_context"]
