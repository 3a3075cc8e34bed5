"""Time to infer one structure, object-level model vs pair-level models, side by side.

    python bench/predict.py [--ks 10 20 50 100] [--frames 200] [--repeats 5] [--device cpu]
                            [--threads 1] [--clock cpu|wall]

For each K, one episode of T frames (a random planar chain) goes through the whole prediction
path of `structure-learning predict` (normalisation, features, network, symmetrisation) for
`transformer` (object level: one forward pass for all K keypoints), `lstm_freq_jerk` and
`lstm_context` (pair level: one sample per pair, K (K - 1) / 2 of them). The networks are
randomly initialised with the settings their training uses (the train config with
`model=NAME`: its `net`, and its features with the model's own over them; the timing does not depend on the weights); `lstm_context` is built with
k_max = K. Timing is CPU seconds of the process on one torch
thread by default (`--clock cpu --threads 1`: steady on a machine shared with other work;
`--clock wall` for elapsed time, always on `--device cuda`). Prints a table of seconds
(fastest of a few runs), the growth exponent of each model's time over K (least squares on
log t = a + b log K), then the transformer's speedup over `lstm_context` at K = 50 and its
exponent: the last two lines are `speedup_k50=` and `exponent=`.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np
import torch
from omegaconf import OmegaConf

from structure_learning.data.synthetic import side_by_side_chains
from structure_learning.inference.packaged import PackagedModel
from structure_learning.inference.predictor import predictor_from_packaged
from structure_learning.models import build_model

MODELS = ("transformer", "lstm_freq_jerk", "lstm_context")
CONF = Path(__file__).resolve().parent.parent / "conf"


def random_chain(k: int, t: int, seed: int = 0) -> np.ndarray:
    """A planar chain of k keypoints moving for t frames: [T, K, 2]."""
    return side_by_side_chains(k, t, seed=seed, link_length=(0.5, 1))


def trained_settings(name: str) -> tuple[dict, dict]:
    """(net settings, feature settings) of a training run of NAME: the train config composed
    with `model=NAME`, its `net` and its features as a run reads them
    (`structure_learning.training.run.feature_settings`); ranges of `scaling: dataset` stand in
    for those a run fits (the timing does not depend on them)."""
    from hydra import compose, initialize_config_dir

    from structure_learning.training.run import feature_settings

    with initialize_config_dir(config_dir=str(CONF), version_base="1.3"):
        cfg = compose("train", overrides=[f"model={name}"])
    net = {k: v for k, v in OmegaConf.to_container(cfg.model.net).items() if v is not None}
    features = feature_settings(cfg)
    if features.get("scaling") == "dataset" and not features.get("fitted_ranges"):
        features["fitted_ranges"] = {"xy": [-1.0, 1.0], "jerk": [-0.1, 0.1], "psd": [0.0, 1.0]}
    return net, features


def predictor(name: str, k: int, device: str):
    kwargs, features = trained_settings(name)
    if name == "lstm_context":
        kwargs["k_max"] = k
    net = build_model(name, **kwargs)
    packaged = PackagedModel(
        model=name, model_kwargs=kwargs, feature_config=features, state_dict=net.state_dict()
    )
    return predictor_from_packaged(packaged).to(device)


def seconds(pred, x: np.ndarray, repeats: int, clock, budget_s: float = 2.0) -> float:
    """Fastest of up to `repeats` runs (the least disturbed by other work on the machine);
    runs stop early once they have taken `budget_s` together."""
    times = []
    while len(times) < repeats and sum(times) < budget_s:
        start = clock()
        pred.probabilities([x])  # returns numpy, so GPU work has finished
        times.append(clock() - start)
    return min(times)


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--ks", type=int, nargs="+", default=[10, 20, 50, 100])
    parser.add_argument("--frames", type=int, default=200)
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--device", default="cpu", help="cpu or cuda")
    parser.add_argument("--threads", type=int, default=1, help="torch CPU threads")
    parser.add_argument(
        "--clock",
        choices=("cpu", "wall"),
        default="cpu",
        help="cpu: CPU seconds of this process (steady on a shared machine); wall: elapsed",
    )
    args = parser.parse_args(argv)
    if args.device == "cuda":
        args.clock = "wall"  # GPU work is not CPU time of this process
    torch.manual_seed(0)
    torch.set_num_threads(args.threads)
    clock = time.process_time if args.clock == "cpu" else time.perf_counter
    where = (
        torch.cuda.get_device_name()
        if args.device == "cuda"
        else f"{torch.get_num_threads()} CPU thread(s)"
    )
    print(f"torch {torch.__version__} on {where}, T = {args.frames}, {args.clock} seconds")
    warm = random_chain(min(args.ks), args.frames)
    for m in MODELS:  # warm-up: kernels, allocators, thread pools
        predictor(m, min(args.ks), args.device).probabilities([warm])
    print(f"{'K':>5} {'pairs':>6} " + " ".join(f"{m + ' [s]':>18}" for m in MODELS))
    table: dict[str, list[float]] = {m: [] for m in MODELS}
    for k in args.ks:
        x = random_chain(k, args.frames, seed=k)
        for m in MODELS:
            table[m].append(seconds(predictor(m, k, args.device), x, args.repeats, clock))
        row = " ".join(f"{table[m][-1]:>18.4f}" for m in MODELS)
        print(f"{k:>5} {k * (k - 1) // 2:>6} {row}", flush=True)
    logk = np.log(args.ks)
    for m in MODELS:
        slope = np.polyfit(logk, np.log(table[m]), 1)[0]
        print(f"growth exponent of {m} over K: {slope:.2f}")
    exponent = np.polyfit(logk, np.log(table["transformer"]), 1)[0]
    if 50 in args.ks:
        i = args.ks.index(50)
        speedup = table["lstm_context"][i] / table["transformer"][i]
    else:
        speedup = float("nan")
    print(f"speedup_k50={speedup:.1f}")
    print(f"exponent={exponent:.2f}")


if __name__ == "__main__":
    main()
