"""How well the model's link probabilities are calibrated: expected calibration error (ECE)
and reliability bins on held-out synthetic test sets.

    python -m bench.calibration [--model NAME|FILE.pt] [--episodes-per-structure 25]
                                [--movers 10] [--seed 7] [--bins 10] [--planar FILE.h5]
                                [--spatial FILE.h5] [--bodies FILE.h5]
                                [--sets planar spatial bodies movers]
                                [--figure PATH.png] [--json OUT] [--threads 1]

Sets (every unordered pair of keypoints of every scene is one prediction; its label is
whether the pair is a link):

- `planar`: planar arms, `python -m arms dataset=fixed episodes_per_structure=N seed=S`
  (eight families), all episodes of the file;
- `spatial`: spatial arms, the same with `dataset=spatial_fixed`;
- `bodies`: walking bodies (people, four-legged animals, trees between) through one camera,
  `dataset=bodies camera=tilted camera.tilt=[20,89]`, 2-D images as a pose tracker gives;
- `movers`: scenes of independent movers and no structure
  (structure_learning.data.synthetic.STRUCTURELESS_SCENES: `--movers` scenes per kind, in 2-D
  and 3-D, 6 keypoints, 200 frames), seeds apart from bench/structureless.py's.

The arms files are generated into a temporary folder (one process; seconds) with a seed the
shipped model was not trained on (it was trained on seeds 0-2), unless `--planar` /
`--spatial` / `--bodies` name existing files. ECE: `structure_learning.metrics.expected_calibration_error`, `--bins`
equal-width bins weighted by their counts. Prints per set (name=value lines) `ece_<set>`,
`pairs_<set>`, `link_rate_<set>` (the share of pairs that are links) and `mean_p_<set>` (the
mean probability), and `ece_all` over the sets pooled. `--figure` writes the reliability
diagram (the share of links against the mean probability per bin, one line per set, and the
counts per bin); `--json` the bins.

Bad input (an unknown model, a missing or unreadable file, a generator failure): one line on
stderr, exit 2.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import warnings
from pathlib import Path

import numpy as np

from bench.common import load_model

SETS = ("planar", "spatial", "bodies", "movers")
#: the generator's overrides of each arms set
DATASETS = {
    "planar": ["dataset=fixed"],
    "spatial": ["dataset=spatial_fixed"],
    "bodies": ["dataset=bodies", "camera=tilted", "camera.tilt=[20,89]"],
}


class BenchError(Exception):
    """A problem to report in one line."""


def generate(overrides: list[str], out: Path, per_structure: int, seed: int) -> Path:
    """One arms file through the generator's command line (one worker process)."""
    cmd = [
        sys.executable,
        "-m",
        "arms",
        *overrides,
        f"episodes_per_structure={per_structure}",
        f"seed={seed}",
        "workers=1",
        "progress=false",
        "overwrite=true",
        f"out={out}",
    ]
    done = subprocess.run(cmd, capture_output=True, text=True)
    if done.returncode != 0 or not out.is_file():
        last = (done.stderr.strip().splitlines() or ["no message"])[-1]
        raise BenchError(f"python -m arms {' '.join(overrides)} failed: {last}")
    return out


def arms_scenes(path: Path) -> list[tuple[np.ndarray, np.ndarray]]:
    """(keypoints [T, K, D], adjacency [K, K]) of every episode of an arms file."""
    from arms.schema import SchemaError, read_episodes

    try:
        ep = read_episodes(path)
    except (FileNotFoundError, SchemaError, OSError) as e:
        raise BenchError(str(e).splitlines()[0]) from None
    out = []
    for e in range(len(ep)):
        k = int(ep["n_keypoints"][e])
        out.append(
            (
                np.asarray(ep["keypoints"][e][:, :k], np.float64),
                np.asarray(ep["adjacency"][e][:k, :k]),
            )
        )
    return out


def mover_scenes(per_kind: int, seed: int) -> list[tuple[np.ndarray, np.ndarray]]:
    """`per_kind` scenes of every structureless kind, 2-D and 3-D."""
    from structure_learning.data import synthetic

    out = []
    for place, kind in enumerate(synthetic.STRUCTURELESS_SCENES):
        for dim in (2, 3):
            x, a = synthetic.structureless_scenes(
                kind, n=per_kind, dim=dim, seed=1000 * seed + 10 * place + dim + 500_000
            )
            out += list(zip(x, a))
    return out


def pair_predictions(scenes, predictor) -> tuple[np.ndarray, np.ndarray]:
    """(probabilities, labels) of every unordered pair of every scene."""
    from structure_learning import infer_structure

    results = infer_structure([x for x, _ in scenes], predictor=predictor)
    probs, labels = [], []
    for (_, a), r in zip(scenes, results):
        iu = np.triu_indices(len(a), 1)
        probs.append(r.probabilities[iu])
        labels.append(a[iu] > 0)
    return np.concatenate(probs), np.concatenate(labels)


def figure(tables: dict, eces: dict, path: Path, title: str) -> None:
    """Reliability diagram: share of links against mean probability per bin (one line per
    set, the diagonal is perfect calibration) and the number of pairs per bin."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax, hx) = plt.subplots(
        2, 1, figsize=(5.6, 6.4), sharex=True, gridspec_kw={"height_ratios": [3, 1.3]}
    )
    ax.plot([0, 1], [0, 1], color="0.6", lw=1, ls="--", label="calibrated")
    n_bins = len(next(iter(tables.values())))
    width = 1.0 / n_bins / (len(tables) + 1)
    for c, (name, table) in enumerate(tables.items()):
        full = [b for b in table if b["count"]]
        ax.plot(
            [b["mean_prob"] for b in full],
            [b["frac_pos"] for b in full],
            "o-",
            color=f"C{c}",
            label=f"{name} (ECE {eces[name]:.3f})",
        )
        hx.bar(
            [b["lo"] + (c + 0.5) * width for b in full],
            [b["count"] for b in full],
            width=width,
            color=f"C{c}",
        )
    ax.set_ylabel("share of pairs that are links")
    ax.set_xlim(0, 1)
    ax.set_ylim(-0.02, 1.02)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, loc="upper left")
    ax.set_title(title, fontsize=9)
    hx.set_yscale("log")
    hx.set_ylabel("pairs per bin")
    hx.set_xlabel("predicted link probability")
    hx.grid(alpha=0.3)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--model", default=None, help="model name or packaged .pt (default: shipped)")
    ap.add_argument("--episodes-per-structure", type=int, default=25)
    ap.add_argument("--movers", type=int, default=10, help="scenes per mover kind and dim")
    ap.add_argument("--seed", type=int, default=7, help="seed of the generated test sets")
    ap.add_argument("--bins", type=int, default=10)
    ap.add_argument("--planar", default=None, help="an arms file instead of generating one")
    ap.add_argument("--spatial", default=None, help="an arms file instead of generating one")
    ap.add_argument("--bodies", default=None, help="an arms file instead of generating one")
    ap.add_argument("--sets", nargs="+", default=list(SETS), choices=SETS)
    ap.add_argument("--figure", default=None, help="write the reliability diagram here (PNG)")
    ap.add_argument("--json", default=None, help="write ECE and bins here")
    ap.add_argument("--threads", type=int, default=1, help="torch CPU threads")
    args = ap.parse_args(argv)
    if args.bins < 1 or args.episodes_per_structure < 1 or args.movers < 1:
        print(
            "calibration.py: --bins, --episodes-per-structure, --movers must be >= 1",
            file=sys.stderr,
        )
        return 2

    import torch

    from structure_learning.inference.api import StructureWarning
    from structure_learning.inference.packaged import ModelFileError
    from structure_learning.inference.readers import InputError
    from structure_learning.metrics import expected_calibration_error

    torch.set_num_threads(args.threads)
    # still keypoints (an arm's base) are expected here: their warning is no news
    warnings.filterwarnings("ignore", category=StructureWarning)
    try:
        predictor = load_model(args.model)
        with tempfile.TemporaryDirectory() as tmp:
            scenes = {}
            for name in args.sets:
                if name == "movers":
                    scenes[name] = mover_scenes(args.movers, args.seed)
                    continue
                given = getattr(args, name)
                path = Path(given) if given else Path(tmp) / f"{name}.h5"
                if not given:
                    generate(DATASETS[name], path, args.episodes_per_structure, args.seed)
                scenes[name] = arms_scenes(path)
        preds = {name: pair_predictions(s, predictor) for name, s in scenes.items()}
    except (BenchError, InputError, ModelFileError, OSError) as e:
        print(f"calibration.py: {str(e).splitlines()[0]}", file=sys.stderr)
        return 2
    lines, eces, tables = {"model": predictor.name}, {}, {}
    for name, (p, y) in preds.items():
        eces[name], tables[name] = expected_calibration_error(p, y, args.bins, return_bins=True)
        lines[f"ece_{name}"] = round(eces[name], 4)
        lines[f"scenes_{name}"] = len(scenes[name])
        lines[f"pairs_{name}"] = int(len(p))
        lines[f"link_rate_{name}"] = round(float(y.mean()), 4)
        lines[f"mean_p_{name}"] = round(float(p.mean()), 4)
    p_all = np.concatenate([p for p, _ in preds.values()])
    y_all = np.concatenate([y for _, y in preds.values()])
    lines["ece_all"] = round(expected_calibration_error(p_all, y_all, args.bins), 4)
    for key, value in lines.items():
        print(f"{key}={value}")
    if args.figure:
        title = f"{predictor.name}: reliability on held-out synthetic sets (seed {args.seed})"
        figure(tables, eces, Path(args.figure), title)
        print(f"figure={args.figure}")
    if args.json:
        doc = {"summary": lines, "settings": vars(args), "bins": tables}
        Path(args.json).parent.mkdir(parents=True, exist_ok=True)
        Path(args.json).write_text(json.dumps(doc, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
