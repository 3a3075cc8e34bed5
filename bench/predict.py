"""Time to infer one structure, object-level model against pair-level models, side by side.

    python -m bench.predict [--ks 10 20 50 100] [--frames 200] [--repeats 5] [--device cpu]
                            [--threads 1] [--clock cpu|wall]

For each K, one episode of T frames (a random planar chain) goes through the whole prediction
path of `structure-learning predict` (normalisation, features, network, symmetrisation) for
`transformer` (object level: one forward pass for all K keypoints), `lstm_freq_jerk` and
`lstm_context` (pair level: one sample per pair, K (K - 1) / 2 of them), in turn at each K.
The networks are randomly initialised with the settings their training uses (the train config
with `model=NAME`: its `net`, and its features with the model's own over them; the timing does
not depend on the weights); `lstm_context` is built with k_max = K. Timing is CPU seconds of
the process on one torch thread by default (`--clock cpu --threads 1`: steady on a machine
shared with other work; `--clock wall` for elapsed time, always on `--device cuda`), the
fastest of up to `--repeats` runs. Prints a table of seconds, then the figures
`exponent_<model>=` (the growth of each model's time over K: least squares on
log t = a + b log K), `speedup_k50=` (`lstm_context`'s time over the transformer's at K = 50)
and `exponent=` (the transformer's).
"""

from __future__ import annotations

import numpy as np
import torch
from omegaconf import OmegaConf

from bench.common import CLOCKS, fastest, figure, growth_exponent, parser, train_config
from structure_learning.data.synthetic import side_by_side_chains
from structure_learning.inference.packaged import PackagedModel
from structure_learning.inference.predictor import predictor_from_packaged
from structure_learning.models import build_model

MODELS = ("transformer", "lstm_freq_jerk", "lstm_context")


def random_chain(k: int, t: int, seed: int = 0) -> np.ndarray:
    """A planar chain of k keypoints moving for t frames: [T, K, 2]."""
    return side_by_side_chains(k, t, seed=seed, link_length=(0.5, 1))


def trained_settings(name: str) -> tuple[dict, dict]:
    """(net settings, feature settings) of a training run of NAME: the train config composed
    with `model=NAME`, its `net` and its features as a run reads them
    (`structure_learning.training.run.feature_settings`); ranges of `scaling: dataset` stand in
    for those a run fits (the timing does not depend on them)."""
    from structure_learning.training.run import feature_settings

    cfg = train_config([f"model={name}"])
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


def seconds(pred, x: np.ndarray, repeats: int, clock) -> float:
    """The fastest of up to `repeats` predictions of x; the runs stop once they took 2 s."""
    # probabilities returns numpy, so GPU work has finished when the clock stops
    return fastest(lambda: pred.probabilities([x]), repeats, clock, budget_s=2.0)[0]


def main(argv: list[str] | None = None) -> int:
    ap = parser("bench.predict", __doc__)
    ap.add_argument("--ks", type=int, nargs="+", default=[10, 20, 50, 100])
    ap.add_argument("--frames", type=int, default=200)
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--device", default="cpu", choices=("cpu", "cuda"))
    ap.add_argument("--threads", type=int, default=1, help="torch CPU threads")
    ap.add_argument(
        "--clock",
        choices=tuple(CLOCKS),
        default="cpu",
        help="cpu: CPU seconds of this process (steady on a shared machine); wall: elapsed",
    )
    args = ap.parse_args(argv)
    if min(args.ks) < 2 or args.repeats < 1 or args.threads < 1:
        ap.error("--ks take 2 keypoints or more, --repeats and --threads 1 or more")
    if args.device == "cuda" and not torch.cuda.is_available():
        return ap.fail("--device cuda: CUDA is not available here")
    if args.device == "cuda":
        args.clock = "wall"  # GPU work is not CPU time of this process
    torch.manual_seed(0)
    torch.set_num_threads(args.threads)
    clock = CLOCKS[args.clock]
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
    for m in MODELS:
        figure(f"exponent_{m}", growth_exponent(args.ks, table[m]), ".2f")
    if 50 in args.ks:
        i = args.ks.index(50)
        speedup = table["lstm_context"][i] / table["transformer"][i]
    else:
        speedup = float("nan")
    figure("speedup_k50", speedup, ".1f")
    figure("exponent", growth_exponent(args.ks, table["transformer"]), ".2f")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
