"""The default model on camera views of planar scenes: with and without its view rectification.

    python -m bench.views [--data data/fixed.h5] [--split unseen] [--episodes 200]
                          [--tilts 0 15 30 45 60] [--perspective 0 0.3] [--noise 0 0.01]
                          [--checkpoint FILE.pt] [--threads 1] [--figure PATH.png]

The test part of a dataset file (planar scenes in plane coordinates), each episode seen through
an orthographic or perspective camera (arms.camera: tilt between the image plane and the plane
of motion as given, azimuth and in-image roll uniform per episode, seeded), with Gaussian noise
on the image positions (sigma a fraction of the episode's mean link length). The same weights
run twice side by side, the packaged model as it is with `view=rectify` (each scene mapped back
onto its plane first, structure_learning/views.py) and with `view=plane` (the positions taken as
the plane of motion, the model before the rectification existed). Prints pooled F1 per (noise,
perspective, tilt) for both and the CPU ms per scene (one torch thread, batches of the
predictor), then the figures `f1_rectify_min=` (the lowest F1 of the rectified model over the
settings), `f1_plane_min=` and `time_ratio=` (rectify / plane, CPU time over all settings).
With `--figure`, also F1 against tilt: one line per (noise, perspective), solid with the
rectification, dashed without.
"""

from __future__ import annotations

import copy
from pathlib import Path

import numpy as np
import torch

from arms import camera
from bench.common import (
    CLOCKS,
    INPUT_ERRORS,
    ROOT,
    figure,
    parser,
    pooled_scores,
    read_test_part,
    repo_path,
)
from structure_learning.data import transforms
from structure_learning.inference.predictor import load_predictor

CLOCK = CLOCKS["cpu"]


def viewed(x: np.ndarray, links: np.ndarray, tilt: float, perspective: float, noise: float, rng):
    """x [T, K, 2] in plane coordinates -> the camera's image [T, K, 2], with noise."""
    view = camera.sample_view(
        rng, (tilt, tilt), (0.0, 360.0), (perspective, perspective), (0.0, 360.0)
    )
    centre, extent = camera.scene_frame(x)
    image = camera.project(x, view, centre, extent)
    if noise:
        image = transforms.add_noise(image, noise, transforms.mean_link_length(x, links), rng)
    return image


def main(argv: list[str] | None = None) -> int:
    ap = parser("bench.views", __doc__)
    ap.add_argument("--data", default=str(ROOT / "data" / "fixed.h5"))
    ap.add_argument("--split", default="unseen")
    ap.add_argument("--episodes", type=int, default=200)
    ap.add_argument("--tilts", type=float, nargs="+", default=[0, 15, 30, 45, 60])
    ap.add_argument("--perspective", type=float, nargs="+", default=[0.0, 0.3])
    ap.add_argument("--noise", type=float, nargs="+", default=[0.0, 0.01])
    ap.add_argument(
        "--checkpoint", default=None, help="a packaged relational model (default: shipped)"
    )
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--figure", default=None, help="write F1 against tilt to this PNG")
    args = ap.parse_args(argv)
    if args.episodes < 1 or args.threads < 1 or min(args.noise) < 0:
        ap.error("--episodes and --threads take 1 or more, --noise 0 or more")
    if not Path(args.data).is_file():
        return ap.fail(f"{args.data}: no such dataset file")
    torch.set_num_threads(args.threads)
    try:
        rectify = load_predictor(checkpoint=args.checkpoint)
        data = read_test_part(args.data, args.split, args.episodes)
    except INPUT_ERRORS as err:
        return ap.fail(str(err))
    if not hasattr(getattr(rectify.network, "config", None), "view"):
        return ap.fail(f"{repo_path(rectify.checkpoint)}: not a relational model (no view option)")
    rectify.network.config.view = "rectify"
    plane = copy.copy(rectify)
    plane.network = copy.deepcopy(rectify.network)
    plane.network.config.view = "plane"
    truths = [s.adjacency for s in data]
    print(f"{args.data} split {args.split}: {len(data)} test episodes; F1 (rectify / plane)")
    print(f"{'noise':>6} {'persp':>6} {'tilt':>5} {'rectify':>8} {'plane':>8}")
    lows = {"rectify": 1.0, "plane": 1.0}
    cpu = {"rectify": 0.0, "plane": 0.0}
    rows = []
    for noise in args.noise:
        for pers in args.perspective:
            for tilt in args.tilts:
                rng = np.random.default_rng([int(tilt * 10), int(pers * 100), int(noise * 1e4)])
                images = [viewed(s.keypoints, s.links, tilt, pers, noise, rng) for s in data]
                row = {}
                for name, pred in (("rectify", rectify), ("plane", plane)):
                    t0 = CLOCK()
                    probs = pred.probabilities(images)
                    cpu[name] += CLOCK() - t0
                    row[name] = pooled_scores(probs, truths)["f1"]
                    lows[name] = min(lows[name], row[name])
                rows.append((noise, pers, tilt, row["rectify"], row["plane"]))
                print(
                    f"{noise:6.3f} {pers:6.2f} {tilt:5.0f} {row['rectify']:8.4f} {row['plane']:8.4f}"
                )
    n = len(data) * len(args.noise) * len(args.perspective) * len(args.tilts)
    print(
        f"CPU ms per scene: rectify {1000 * cpu['rectify'] / n:.1f}, "
        f"plane {1000 * cpu['plane'] / n:.1f}"
    )
    figure("f1_rectify_min", lows["rectify"], ".4f")
    figure("f1_plane_min", lows["plane"], ".4f")
    figure("time_ratio", cpu["rectify"] / max(cpu["plane"], 1e-9), ".2f")
    if args.figure:
        tilt_figure(rows, Path(args.figure), f"{Path(args.data).name}, {len(data)} test scenes")
        figure("figure_file", args.figure)
    return 0


def tilt_figure(rows, path: Path, title: str) -> None:
    """F1 against tilt, one colour per (noise, perspective); solid: the model with its view
    rectification, dashed: the same weights reading the image as the plane of motion."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6.4, 4.2))
    settings = sorted({(n, p) for n, p, *_ in rows})
    for c, (noise, pers) in enumerate(settings):
        sel = [r for r in rows if (r[0], r[1]) == (noise, pers)]
        tilts = [r[2] for r in sel]
        label = f"noise {100 * noise:g} %, perspective {pers:g}"
        ax.plot(tilts, [r[3] for r in sel], "o-", color=f"C{c}", label=label)
        ax.plot(tilts, [r[4] for r in sel], "x--", color=f"C{c}", alpha=0.6)
    ax.set_xlabel("camera tilt (deg between image plane and plane of motion)")
    ax.set_ylabel("pooled F1")
    ax.set_ylim(-0.02, 1.02)
    ax.set_title(f"{title}: rectified (solid) and as the plane (dashed)", fontsize=9)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, loc="lower left")
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


if __name__ == "__main__":
    raise SystemExit(main())
