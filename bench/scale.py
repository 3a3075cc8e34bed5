"""Crowded scenes: the default model against the all-pairs floor, K = 100 ... 2000, side by side.

    python -m bench.scale [--ks 100 200 400 800 1000 2000] [--frames 200] [--repeats 3]
                          [--dense-up-to 200] [--threads 1] [--device cpu]

Scenes of K / 10 planar chains of 10 keypoints side by side
(`structure_learning.data.synthetic.crowded_scene`: links 0.25 long, chains 3 units apart,
joints each swung by one sine; keypoint order shuffled). For each K, each method in a process of
its own (so the peak memory is its own), one after another:
- `relational`: `infer_structure(keypoints)` with the shipped default model, loaded before the
  clock starts (on K >= SPARSE_FROM keypoints it runs on the candidate edges of each keypoint's
  nearest partners: `Relational.edge_logits`), CPU seconds of the process on one torch thread
  (wall seconds on `--device cuda`), the fastest of `--repeats` runs; its F1 at threshold 0.5;
- `floor`: what any method that looks at every pair must do: each pair's distance over time
  and its coefficient of variation, numpy float32, blocks of 64 rows;
- `dense` (K <= --dense-up-to): the same model on every pair, as trained (the path before the
  edge list), and whether its predictions at 0.5 are those of `relational`.
Peak memory is the process's maximum resident set (ru_maxrss), imports included. Prints the
table and `crossover:` (dense and edge-list time of the network alone at small K, the
measurement behind SPARSE_FROM), then the figures `crossover_k=` (the smallest K of that line
from which the edge list is the faster path at every larger K), `f1_min=` (relational's lowest
F1 over the K), `dense_same=` (yes: the dense path predicted the same links at every K it ran),
`ratio_k1000=` (relational / floor at K = 1000), `exponent=` (growth of relational's time over
K in [100, 1000], least squares on log t = a + b log K) and `peak_gb_k1000=`.
"""

from __future__ import annotations

import argparse
import json
import resource
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

from bench.common import CLOCKS, ROOT, fastest, figure, growth_exponent, parser, pooled_scores
from structure_learning.data.synthetic import crowded_scene  # chains of 10 keypoints

CROSSOVER_KS = (11, 16, 22, 32, 44, 64)


def all_pairs_floor(x: np.ndarray, block: int = 64) -> np.ndarray:
    """Coefficient of variation of every pair's distance over time: [T, K, 2] -> [K, K]."""
    x = x.astype(np.float32)
    k = x.shape[1]
    cv = np.empty((k, k), np.float32)
    for s in range(0, k, block):
        d = np.sqrt(((x[:, s : s + block, None] - x[:, None, :]) ** 2).sum(-1))  # [T, b, K]
        cv[s : s + block] = d.std(0) / np.maximum(d.mean(0), 1e-12)
    return cv


def one(method: str, k: int, args, out: Path) -> dict:
    """Run one method on one K in this process; the adjacency it finds goes to `out`."""
    x, truth = crowded_scene(k, args.frames)
    clock = CLOCKS["wall" if args.device == "cuda" else "cpu"]
    if method == "floor":
        seconds, _ = fastest(lambda: all_pairs_floor(x), args.repeats, clock, budget_s=20.0)
        adjacency = None
    else:
        import torch

        from structure_learning import infer_structure
        from structure_learning.inference.predictor import load_predictor

        torch.set_num_threads(args.threads)
        predictor = load_predictor("relational").to(args.device)
        if method == "dense":
            predictor.network.sparse_from = None
        seconds, result = fastest(
            lambda: infer_structure(x, predictor=predictor), args.repeats, clock, budget_s=20.0
        )
        adjacency = result.adjacency
        np.save(out, adjacency)
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 2**20  # KiB -> GiB
    row = {"method": method, "k": k, "seconds": seconds, "peak_gb": peak}
    if adjacency is not None:
        row["f1"] = pooled_scores([adjacency], [truth])["f1"]
    return row


def crossover(threads: int, frames: int = 200) -> tuple[int, list[tuple[int, float, float]]]:
    """(SPARSE_FROM, [(K, dense s, edge-list s)]): the network's time on both paths at small K
    (one scene each, fastest of 3, CPU seconds)."""
    import torch

    from structure_learning.inference.predictor import load_predictor

    torch.set_num_threads(threads)
    net = load_predictor("relational").network
    saved = net.sparse_from
    rows = []
    for k in CROSSOVER_KS:
        x = torch.from_numpy(crowded_scene(k, frames)[0].swapaxes(0, 1).astype(np.float32))[None]
        mask = torch.ones(1, k, dtype=torch.bool)
        row = []
        for sparse_from in (None, 0):
            net.sparse_from = sparse_from

            def run(x=x, mask=mask):
                with torch.inference_mode():
                    return net(x, mask)

            row.append(fastest(run, 3)[0])
        rows.append((k, row[0], row[1]))
    net.sparse_from = saved
    return saved, rows


def faster_from(rows: list[tuple[int, float, float]]) -> int | None:
    """The smallest K from which the edge list is faster at every larger K of `rows`."""
    found = None
    for k, dense, edges in reversed(rows):
        if edges >= dense:
            break
        found = k
    return found


def main(argv: list[str] | None = None) -> int:
    ap = parser("bench.scale", __doc__)
    ap.add_argument("--ks", type=int, nargs="+", default=[100, 200, 400, 800, 1000, 2000])
    ap.add_argument("--frames", type=int, default=200)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--threads", type=int, default=1, help="torch CPU threads")
    ap.add_argument("--device", default="cpu", choices=("cpu", "cuda"), help="cuda: wall seconds")
    ap.add_argument(
        "--dense-up-to", type=int, default=200, help="largest K for the dense path (memory ~K^3)"
    )
    ap.add_argument("--one", nargs=2, metavar=("METHOD", "K"), help=argparse.SUPPRESS)
    ap.add_argument("--save", help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if min(args.ks) < 2 or args.repeats < 1 or args.threads < 1:
        ap.error("--ks take 2 keypoints or more, --repeats and --threads 1 or more")
    if args.one:
        print(json.dumps(one(args.one[0], int(args.one[1]), args, Path(args.save))))
        return 0
    common = ["--frames", str(args.frames), "--repeats", str(args.repeats)]
    common += ["--threads", str(args.threads), "--device", args.device]
    rows: dict[tuple[str, int], dict] = {}
    head = f"{'K':>5} {'relational [s]':>14} {'floor [s]':>10} {'ratio':>6} {'peak [GB]':>9}"
    head += f" {'F1':>6} {'floor peak':>10} {'dense [s]':>10} {'dense peak':>10} {'same':>5}"
    clock = "wall" if args.device == "cuda" else "CPU"
    print(f"T = {args.frames}, {args.threads} torch thread(s), {args.device}, {clock} seconds")
    print(head)
    same_all = True
    with tempfile.TemporaryDirectory() as tmp:
        for k in args.ks:
            methods = ["relational", "floor"] + (["dense"] if k <= args.dense_up_to else [])
            for method in methods:
                save = Path(tmp) / f"{method}_{k}.npy"
                cmd = [sys.executable, "-m", "bench.scale", "--one", method, str(k)]
                done = subprocess.run(
                    cmd + ["--save", str(save)] + common, capture_output=True, text=True, cwd=ROOT
                )
                if done.returncode:
                    print(done.stderr.strip().splitlines()[-1], file=sys.stderr)
                    return 1
                rows[method, k] = json.loads(done.stdout.strip().splitlines()[-1])
            r, fl = rows["relational", k], rows["floor", k]
            line = f"{k:>5} {r['seconds']:>14.3f} {fl['seconds']:>10.3f}"
            line += f" {r['seconds'] / fl['seconds']:>6.2f} {r['peak_gb']:>9.2f} {r['f1']:>6.4f}"
            line += f" {fl['peak_gb']:>10.2f}"
            if ("dense", k) in rows:
                d = rows["dense", k]
                same = np.array_equal(
                    np.load(Path(tmp) / f"dense_{k}.npy"),
                    np.load(Path(tmp) / f"relational_{k}.npy"),
                )
                same_all &= same
                line += f" {d['seconds']:>10.3f} {d['peak_gb']:>10.2f} {'yes' if same else 'NO':>5}"
            print(line, flush=True)
    sparse_from, cross = crossover(args.threads)
    parts = ", ".join(f"K={k} {dense:.3f}/{edges:.3f}" for k, dense, edges in cross)
    print(f"crossover: dense/edge-list CPU s, SPARSE_FROM={sparse_from}: {parts}")
    figure("crossover_k", faster_from(cross))
    figure("f1_min", min(rows["relational", k]["f1"] for k in args.ks), ".4f")
    figure("dense_same", "yes" if same_all else "no")
    ks = [k for k in args.ks if 100 <= k <= 1000]
    exponent = growth_exponent(ks, [rows["relational", k]["seconds"] for k in ks])
    if 1000 in args.ks:
        r, fl = rows["relational", 1000], rows["floor", 1000]
        figure("ratio_k1000", r["seconds"] / fl["seconds"], ".3f")
    figure("exponent", exponent, ".2f")
    if 1000 in args.ks:
        figure("peak_gb_k1000", rows["relational", 1000]["peak_gb"], ".2f")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
