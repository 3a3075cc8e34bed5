"""Tiny packaged model files: randomly initialised models of the registry."""

TINY = {
    "transformer": dict(hidden=8, d_model=8, heads=2, encoder_layers=1, feedforward=16, head_dim=8),
    "lstm_freq_jerk": dict(hidden=8, layers=1, dense=8, dense_layers=1),
    "lstm_context": dict(
        k_max=8, hidden=8, layers=1, context_hidden=4, context_dense=8, dense=8, dense_layers=1
    ),
}


def make_packaged(path, name="transformer", n_frames=64, seed=0, features=None):
    """A randomly initialised model of the registry, saved as a packaged model file."""
    import torch

    from structure_learning.inference.packaged import PackagedModel, save_packaged
    from structure_learning.models import build_model

    torch.manual_seed(seed)
    net = build_model(name, **TINY[name])
    packaged = PackagedModel(
        model=name,
        model_kwargs=TINY[name],
        feature_config=features or {"nperseg": 16, "scaling": "episode"},  # no fitted ranges
        state_dict=net.state_dict(),
        input={"n_frames": n_frames, "k_max": TINY[name].get("k_max")},
        train_command=f"python train.py model={name}",
        metrics={"f1": 0.5},
    )
    save_packaged(packaged, path)
    return path
