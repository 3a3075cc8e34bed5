"""The relational model with its neighbour limits against its first version, side by side.

    python -m bench.relational [--ks 11 22 44 88] [--frames 200] [--repeats 3] [--threads 1]

One scene of K keypoints (random planar chains of 11 keypoints each, side by side, like the
multi-arm scenes) through the network in inference mode, for the current configuration
(the train config with `model=relational`: each keypoint gathers from its 5 nearest partners, triangles over
the 6 nearest third keypoints: cost ~K^2), the first version (`FIRST` below: every partner and
every third keypoint, cost ~K^3) and between them the current one without its
linear-prediction residuals (`no_resid`, prediction_lags=[]: what those features cost), all
randomly initialised (the timing does not depend on the weights), in turn at each K. Timing is
CPU seconds of the process on one torch thread (steady on a machine shared with other work),
the fastest of `--repeats` runs after one off the clock. Prints a table, then the figures
`exponent_<config>=` (the growth of each one's time: least squares on log t = a + b log K),
`resid_cost_k44=` (current over `no_resid` at K = 44), `speedup_k44=` (the first version's
time over the current one's at K = 44) and `exponent=` (the current one's).
"""

from __future__ import annotations

import dataclasses

import torch
from omegaconf import OmegaConf

from bench.common import fastest, figure, growth_exponent, parser, train_config
from structure_learning.data.synthetic import side_by_side_chains
from structure_learning.models.relational import Relational, RelationalConfig

#: the first version of the network, before the neighbour limits, the pair-local distance
#: unit, the gated sums, the log-spaced bands, the residuals and the view search
FIRST = dict(
    distance_scale="scene",
    aggregation="mean",
    triangle_neighbours=0,
    node_neighbours=0,
    spectral_spacing="linear",
    prediction_lags=(),
    view="plane",
)


def scene(k: int, t: int, seed: int = 0, per_chain: int = 11) -> torch.Tensor:
    """[1, K, T, 2]: chains of up to `per_chain` keypoints (links 0.25 long), 3 units apart,
    in order (`structure_learning.data.synthetic.side_by_side_chains`)."""
    x = side_by_side_chains(k, t, seed=seed, per_chain=per_chain)  # [T, K, 2]
    return torch.tensor(x, dtype=torch.float32).permute(1, 0, 2)[None]


def seconds(net: Relational, x: torch.Tensor, repeats: int) -> float:
    mask = torch.ones(x.shape[:2], dtype=torch.bool)

    def run():
        with torch.inference_mode():
            return net(x, mask)

    return fastest(run, repeats, warmup=1)[0]


def main(argv: list[str] | None = None) -> int:
    ap = parser("bench.relational", __doc__)
    ap.add_argument("--ks", type=int, nargs="+", default=[11, 22, 44, 88])
    ap.add_argument("--frames", type=int, default=200)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--threads", type=int, default=1)
    args = ap.parse_args(argv)
    if min(args.ks) < 2 or args.repeats < 1 or args.threads < 1:
        ap.error("--ks take 2 keypoints or more, --repeats and --threads 1 or more")
    torch.set_num_threads(args.threads)
    net = OmegaConf.to_container(train_config(["model=relational"]).model.net, resolve=True)
    current = RelationalConfig(**{k: v for k, v in net.items() if v is not None})
    first = dataclasses.replace(current, **FIRST)
    no_resid = dataclasses.replace(current, prediction_lags=())
    nets = {
        "current": Relational(current).eval(),
        "no_resid": Relational(no_resid).eval(),
        "first": Relational(first).eval(),
    }
    times: dict[str, list[float]] = {name: [] for name in nets}
    print(f"{'K':>5} " + " ".join(f"{name:>10}" for name in nets) + "   (CPU s, one scene)")
    for k in args.ks:
        x = scene(k, args.frames)
        for name, net in nets.items():
            times[name].append(seconds(net, x, args.repeats))
        print(f"{k:>5} " + " ".join(f"{times[n][-1]:>10.4f}" for n in nets), flush=True)
    for name in nets:
        figure(f"exponent_{name}", growth_exponent(args.ks, times[name]), ".2f")
    if 44 in args.ks:
        i = args.ks.index(44)
        figure("resid_cost_k44", times["current"][i] / times["no_resid"][i], ".2f")
        figure("speedup_k44", times["first"][i] / times["current"][i], ".1f")
    figure("exponent", growth_exponent(args.ks, times["current"]), ".2f")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
