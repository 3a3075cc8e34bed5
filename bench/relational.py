"""The relational model with its neighbour limits against its first version, side by side.

    python bench/relational.py [--ks 11 22 44 88] [--frames 200] [--repeats 3] [--threads 1]

One scene of K keypoints (random planar chains of 11 keypoints each, side by side, like the
multi-arm scenes) through the network in inference mode, for the current configuration
(conf/model/relational.yaml: each keypoint gathers from its 5 nearest partners, triangles over
the 6 nearest third keypoints: cost ~K^2) and the first version (the dataclass defaults: every
partner and every third keypoint: cost ~K^3), both randomly initialised (the timing does not
depend on the weights), and between them the current one without its linear-prediction
residuals (`no_resid`, prediction_lags=[]: what those features cost). Timing is CPU seconds of
the process on one torch thread (steady on a machine shared with other work), the fastest of a
few runs. Prints a table, the growth exponent
of each (least squares on log t = a + b log K), `resid_cost_k44=` (current over `no_resid` at
K = 44) and the last two lines `speedup_k44=` (first version's time over the current one's at
K = 44) and `exponent=` (the current one's).
"""

from __future__ import annotations

import argparse
import dataclasses
import time
from pathlib import Path

import numpy as np
import torch
from omegaconf import OmegaConf

from structure_learning.data.synthetic import side_by_side_chains
from structure_learning.models.relational import Relational, RelationalConfig

CONF = Path(__file__).resolve().parents[1] / "conf" / "model" / "relational.yaml"


def scene(k: int, t: int, seed: int = 0, per_chain: int = 11) -> torch.Tensor:
    """[1, K, T, 2]: chains of up to `per_chain` keypoints (links 0.25 long), 3 units apart,
    in order (`structure_learning.data.synthetic.side_by_side_chains`)."""
    x = side_by_side_chains(k, t, seed=seed, per_chain=per_chain)  # [T, K, 2]
    return torch.tensor(x, dtype=torch.float32).permute(1, 0, 2)[None]


def seconds(net: Relational, x: torch.Tensor, repeats: int) -> float:
    mask = torch.ones(x.shape[:2], dtype=torch.bool)
    best = float("inf")
    with torch.inference_mode():
        net(x, mask)  # warm-up
        for _ in range(repeats):
            start = time.process_time()
            net(x, mask)
            best = min(best, time.process_time() - start)
    return best


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--ks", type=int, nargs="+", default=[11, 22, 44, 88])
    parser.add_argument("--frames", type=int, default=200)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--threads", type=int, default=1)
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    current = RelationalConfig(**OmegaConf.to_container(OmegaConf.load(CONF).net))
    first = RelationalConfig(hidden=current.hidden, message_layers=current.message_layers)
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
        print(f"{k:>5} " + " ".join(f"{times[n][-1]:>10.4f}" for n in nets))
    logk = np.log(args.ks)
    slopes = {n: float(np.polyfit(logk, np.log(times[n]), 1)[0]) for n in nets}
    print("exponents: " + ", ".join(f"{n} {s:.2f}" for n, s in slopes.items()))
    if 44 in args.ks:
        i = args.ks.index(44)
        print(f"resid_cost_k44={times['current'][i] / times['no_resid'][i]:.2f}")
        print(f"speedup_k44={times['first'][i] / times['current'][i]:.1f}")
    print(f"exponent={slopes['current']:.2f}")


if __name__ == "__main__":
    main()
