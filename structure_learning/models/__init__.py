"""The thesis models and newer ones as plain `nn.Module`s, and a registry to build them by name.

    build_model(name, **kwargs) -> nn.Module     kwargs are the fields of the model's config
    MODEL_LEVEL[name] -> "pair" | "object"
    MODEL_INPUTS[name] -> names of the forward arguments, in order
    PHYSICS_MODELS[name] -> what a physics baseline does (no network, no training)

What training, predict and evaluate ask of a model by name (capabilities, one place):
`is_physics`, `reads_positions_only` (raw keypoints, any T, 2-D or 3-D), `reads_features`
(the thesis' per-keypoint features of a fixed T, x-y only), `needs_context` (pair models that
also see the episode's other keypoints, in a fixed number of slots).

Features (see `structure_learning.features.keypoint_features`) per keypoint: `xy` x-y
positions [T, 2], `jerk` their time gradient [T, 2], `psd` their Welch PSD [F, 2], each scaled
to [0, 1]. Forward signatures (B batch, T frames, F frequency bins, K keypoint slots):

    lstm_baseline   forward(xy)                      xy [B, 2, T, 2]              -> logits [B]
    lstm_jerk       forward(xy, jerk)                xy, jerk [B, 2, T, 2]        -> logits [B]
    lstm_freq_jerk  forward(xy, jerk, psd)           psd [B, 2, F, 2]             -> logits [B]
    lstm_context    forward(xy, jerk, psd, ctx_xy, ctx_jerk, ctx_psd, ctx_valid, ctx_index, i, j)
                    the pair as above; ctx_xy, ctx_jerk [U, K, T, 2], ctx_psd [U, K, F, 2] and
                    ctx_valid [U, K] bool for the U distinct episodes of the batch;
                    ctx_index [B] episode row of each pair; i, j [B] the pair's keypoint
                    indices (masked out of the context)                          -> logits [B]
    transformer     forward(xy, jerk, psd, mask)     xy, jerk [B, K, T, 2], psd [B, K, F, 2],
                    mask [B, K] bool (True = real keypoint)                -> logits [B, K, K]
    relational      forward(keypoints, mask)         keypoints [B, K, T, 2] raw positions (NaN =
                    missing), mask [B, K]                                  -> logits [B, K, K]

Pair models see the pair (i, j) with i < j as member 0 and 1 of dimension 2. The logits of the
transformer are symmetric; only the upper triangle of the valid block is trained on.
`lstm_context` needs `k_max` (neighbour slots), which training sets from the dataset.
The physics baselines `rigidity` and `rigidity_tree` (structure_learning/models/rigidity.py)
read raw positions and need no training; they are registered in PHYSICS_MODELS.
"""

from __future__ import annotations

import dataclasses

from torch import nn

from structure_learning.models.lstm_baseline import LSTMBaseline, LSTMBaselineConfig
from structure_learning.models.lstm_context import LSTMContext, LSTMContextConfig
from structure_learning.models.lstm_freq_jerk import LSTMFreqJerk, LSTMFreqJerkConfig
from structure_learning.models.lstm_jerk import LSTMJerk, LSTMJerkConfig
from structure_learning.models.relational import Relational, RelationalConfig
from structure_learning.models.transformer import Transformer, TransformerConfig

#: name -> (module class, config dataclass)
MODELS: dict[str, tuple[type[nn.Module], type]] = {
    "lstm_baseline": (LSTMBaseline, LSTMBaselineConfig),
    "lstm_jerk": (LSTMJerk, LSTMJerkConfig),
    "lstm_freq_jerk": (LSTMFreqJerk, LSTMFreqJerkConfig),
    "lstm_context": (LSTMContext, LSTMContextConfig),
    "transformer": (Transformer, TransformerConfig),
    "relational": (Relational, RelationalConfig),
}
MODEL_LEVEL: dict[str, str] = {name: cls.level for name, (cls, _) in MODELS.items()}
MODEL_INPUTS: dict[str, tuple[str, ...]] = {name: cls.inputs for name, (cls, _) in MODELS.items()}

#: models that need no training (structure_learning/models/rigidity.py): name -> what it does
PHYSICS_MODELS: dict[str, str] = {
    "rigidity": "physics baseline: a pair is linked when its distance stays constant "
    "(coefficient of variation below a threshold); no training",
    "rigidity_tree": "rigidity, then a minimum spanning tree per connected object "
    "(n - 1 links per object); no training",
}
#: the inputs of a model that reads raw positions only
POSITION_INPUTS = frozenset({"keypoints", "mask"})


def is_physics(name: str) -> bool:
    """A physics baseline: no network, no training, no checkpoint."""
    return name in PHYSICS_MODELS


def reads_positions_only(name: str) -> bool:
    """Reads raw keypoint positions only (a physics baseline, or a network such as relational):
    any T, 2-D or 3-D keypoints, NaN for missing ones. An unknown name counts as one (it asks
    for no features)."""
    return is_physics(name) or set(MODEL_INPUTS.get(name, POSITION_INPUTS)) <= POSITION_INPUTS


def reads_features(name: str) -> bool:
    """Reads the per-keypoint features (x-y, jerk, PSD of a fixed T; its input size depends
    on them): the thesis models."""
    return not reads_positions_only(name)


def needs_context(name: str) -> bool:
    """A pair model that also sees the episode's other keypoints (in `k_max` slots)."""
    return "ctx_xy" in MODEL_INPUTS.get(name, ())


def config_default(name: str, field: str):
    """The default of a field of model `name`'s config dataclass (e.g. `k_max`)."""
    return {f.name: f.default for f in dataclasses.fields(MODELS[name][1])}[field]


def register_model(name: str, cls: type[nn.Module], config_cls: type) -> None:
    """Add a model under `name` (for new models next to the thesis' five): `cls(config)` must
    build it, `cls.level` be "pair" or "object", and `cls.inputs` name its forward arguments
    among the batch keys of the DataModules."""
    if cls.level not in ("pair", "object"):
        raise ValueError(f"{cls.__name__}.level must be 'pair' or 'object', not {cls.level!r}")
    MODELS[name] = (cls, config_cls)
    MODEL_LEVEL[name] = cls.level
    MODEL_INPUTS[name] = tuple(cls.inputs)


def model_config(name: str, **kwargs):
    """The config dataclass of model `name` with `kwargs` set; one-line ValueError if wrong."""
    if name not in MODELS:
        raise ValueError(f"unknown model '{name}'; known models: {', '.join(MODELS)}")
    config_cls = MODELS[name][1]
    fields = {f.name for f in dataclasses.fields(config_cls)}
    unknown = sorted(set(kwargs) - fields)
    if unknown:
        raise ValueError(
            f"model '{name}' has no setting {', '.join(unknown)}; it has: {', '.join(sorted(fields))}"
        )
    return config_cls(**kwargs)


def output_bias(net: nn.Module) -> nn.Parameter:
    """The bias of a model's final logit: the last linear layer of its `head` MLP (pair models)
    or the head's own `bias` (the transformer's inner-product head)."""
    head = getattr(net, "head", None)
    if isinstance(head, nn.Sequential) and isinstance(head[-1], nn.Linear):
        return head[-1].bias
    if isinstance(getattr(head, "bias", None), nn.Parameter):
        return head.bias
    raise ValueError(f"{type(net).__name__} has no output bias to set")


def build_model(name: str, **kwargs) -> nn.Module:
    """Build model `name` from the fields of its config dataclass (defaults for the rest)."""
    config = model_config(name, **kwargs)
    return MODELS[name][0](config)


__all__ = [
    "MODELS",
    "MODEL_INPUTS",
    "MODEL_LEVEL",
    "PHYSICS_MODELS",
    "POSITION_INPUTS",
    "build_model",
    "config_default",
    "is_physics",
    "model_config",
    "needs_context",
    "output_bias",
    "reads_features",
    "reads_positions_only",
    "register_model",
]
