"""Tiny fake training runs: metrics.json and predictions.h5 as docs/CONTRACTS.md fixes them."""

from __future__ import annotations

import json
from pathlib import Path

import h5py
import numpy as np

K_MAX, E_MAX, T = 6, 5, 48


def fake_predictions(path: Path, seed: int, n: int = 5, multi: bool = False) -> None:
    """Chain arms of 3-5 links moving smoothly; probabilities = truth blurred by noise."""
    rng = np.random.default_rng(100)  # same episodes in every run; only the noise differs
    noise = np.random.default_rng(seed)
    keypoints = np.full((n, T, K_MAX, 2), np.nan, np.float32)
    adjacency = np.zeros((n, K_MAX, K_MAX), np.uint8)
    links = np.full((n, E_MAX, 2), -1, np.int16)
    lengths = np.full((n, E_MAX), np.nan, np.float32)
    n_kp = np.zeros(n, np.int16)
    object_id = np.full((n, K_MAX), -1, np.int16)
    t = np.linspace(0, 2 * np.pi, T)
    for e in range(n):
        k = int(rng.integers(4, K_MAX + 1))
        n_kp[e] = k
        object_id[e, :k] = (np.arange(k) >= k // 2) if multi else 0
        angles = np.cumsum(rng.normal(0, 1, (T, k - 1)) * 0.05 + np.sin(t)[:, None], axis=1)
        seg = rng.uniform(0.1, 0.4, k - 1)
        steps = np.stack([np.cos(angles), np.sin(angles)], -1) * seg[None, :, None]
        keypoints[e, :, 0] = 0.0
        keypoints[e, :, 1:k] = np.cumsum(steps, axis=1)
        for i in range(k - 1):
            adjacency[e, i, i + 1] = adjacency[e, i + 1, i] = 1
            links[e, i] = (i, i + 1)
            lengths[e, i] = seg[i]
    probs = np.clip(adjacency + noise.normal(0, 0.35, adjacency.shape), 0, 1).astype(np.float32)
    probs = np.triu(probs, 1)
    probs = probs + probs.transpose(0, 2, 1)
    with h5py.File(path, "w") as f:
        f["probs"] = probs
        f["adjacency"] = adjacency
        f["n_keypoints"] = n_kp
        f["object_id"] = object_id
        f["links"] = links
        f["link_mean_length"] = lengths
        f.create_dataset(
            "structure",
            data=np.array([f"chain{e % 2}" for e in range(n)], dtype=object),
            dtype=h5py.string_dtype(),
        )
        f.create_dataset(
            "substructure", data=np.array(["a"] * n, dtype=object), dtype=h5py.string_dtype()
        )
        f["episode"] = np.arange(10, 10 + n, dtype=np.int64)
        f["keypoints"] = keypoints
        f.attrs.update(model="m", data="d", kinematics="k", seed=seed, dataset="x", threshold=0.5)


def write_run(
    root: Path,
    model: str = "transformer",
    data: str = "unseen",
    kinematics: str = "fixed",
    seed: int = 0,
    config_id: str = "aaaaaaaaaaaa",
    f1: float = 0.8,
    precision: float = 0.7,
    recall: float = 0.9,
    fp_rate: float | None = None,
    families: dict | None = None,
    predictions: bool = True,
) -> Path:
    """One run directory under `root` with a metrics.json (and a predictions.h5)."""
    run = root / f"{model}_{data}_{kinematics}_{config_id}_{seed}"
    run.mkdir(parents=True)
    metrics = {
        "model": model,
        "data": data,
        "kinematics": kinematics,
        "seed": seed,
        "config_id": config_id,
        "trainer": "quick",
        "test": {
            "precision": precision,
            "recall": recall,
            "f1": f1,
            "ap": 0.9,
            "inter_structure_fp_rate": fp_rate,
            "n_pairs": 100,
        },
        "per_family_f1": families or {},
        "pair_counts": {"train": 10, "val": 5, "test": 100},
        "history": [
            {"epoch": e, "val_f1": f1 * (e + 1) / 3, "val_loss": 1.0 / (e + 1)} for e in range(3)
        ],
        "run_time_s": 1.5,
        "versions": {"structure_learning": "0.1.0"},
    }
    (run / "metrics.json").write_text(json.dumps(metrics))
    if predictions:
        fake_predictions(run / "predictions.h5", seed, multi=data == "multi")
    return run
