"""The real train config, composed as train.py composes it, shrunk for tests."""

from __future__ import annotations

from pathlib import Path

from hydra import compose, initialize_config_dir

ROOT = Path(__file__).resolve().parents[2]
CONF_DIR = ROOT / "conf"

#: tiny networks, so a test run takes a fraction of a second
SMALL_NETS = {
    "lstm_baseline": ["model.net.hidden=8", "model.net.layers=1", "model.net.dense=8"],
    "lstm_jerk": ["model.net.hidden=8", "model.net.layers=1", "model.net.dense=8"],
    "lstm_freq_jerk": ["model.net.hidden=8", "model.net.layers=1", "model.net.dense=8"],
    "lstm_context": [
        "model.net.hidden=8",
        "model.net.layers=1",
        "model.net.dense=8",
        "model.net.context_hidden=4",
        "model.net.context_dense=8",
    ],
    "transformer": [
        "model.net.hidden=8",
        "model.net.d_model=16",
        "model.net.feedforward=16",
        "model.net.head_dim=8",
        "model.net.heads=2",
    ],
    "relational": ["model.net.hidden=8", "model.net.message_layers=1"],
}
MODEL_NAMES = tuple(SMALL_NETS)


def compose_train(overrides: list[str], data_dir: Path, out_dir: Path):
    """The real train config, composed with `overrides`, on CPU, writing into `out_dir`."""
    with initialize_config_dir(config_dir=str(CONF_DIR), version_base="1.3"):
        return compose(
            "train",
            overrides=[
                f"paths.data_dir={data_dir}",
                f"paths.output_dir={out_dir}",
                "features.nperseg=16",
                "loader.num_workers=0",
                "trainer.accelerator=cpu",
                *overrides,
            ],
        )
