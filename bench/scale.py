"""Crowded scenes: the default model against the all-pairs floor, K = 100 ... 2000, side by side.

    python bench/scale.py [--ks 100 200 400 800 1000 2000] [--frames 200] [--dense-up-to 200]
                          [--threads 1] [--device cpu]

Scenes of K / 10 planar chains of 10 keypoints side by side (`bench/relational.py::scene`,
links 0.25 long, chains 3 units apart; keypoint order shuffled). For each K, in a process of
its own (so the peak memory is its own):
- `relational`: `infer_structure(keypoints)` with the shipped default model, loaded before the
  clock starts (on K >= SPARSE_FROM keypoints it runs on the candidate edges of each keypoint's
  nearest partners: `Relational.edge_logits`), CPU seconds of the process on one torch thread
  (wall seconds on `--device cuda`), the fastest of a few runs; its F1 at threshold 0.5;
- `floor`: what any method that looks at every pair must do: each pair's distance over time
  and its coefficient of variation, numpy float32, blocks of 64 rows;
- `dense` (K <= --dense-up-to): the same model on every pair, as trained (the path before the
  edge list), and whether its predictions at 0.5 are those of `relational`.
Peak memory is the process's maximum resident set (ru_maxrss), imports included. Prints the
table, then `crossover:` (dense and edge-list time of the network alone at small K, the
measurement behind SPARSE_FROM) and the last lines `ratio_k1000=` (relational / floor at
K = 1000), `exponent=` (growth of relational's time over K in [100, 1000], least squares on
log t = a + b log K) and `peak_gb_k1000=`.
"""

from __future__ import annotations

import argparse
import json
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from structure_learning.data.synthetic import crowded_scene  # chains of 10 keypoints


def all_pairs_floor(x: np.ndarray, block: int = 64) -> np.ndarray:
    """Coefficient of variation of every pair's distance over time: [T, K, 2] -> [K, K]."""
    x = x.astype(np.float32)
    k = x.shape[1]
    cv = np.empty((k, k), np.float32)
    for s in range(0, k, block):
        d = np.sqrt(((x[:, s : s + block, None] - x[:, None, :]) ** 2).sum(-1))  # [T, b, K]
        cv[s : s + block] = d.std(0) / np.maximum(d.mean(0), 1e-12)
    return cv


def f1(pred: np.ndarray, truth: np.ndarray) -> float:
    iu = np.triu_indices(len(truth), 1)
    p, t = pred[iu] > 0, truth[iu] > 0
    tp = int((p & t).sum())
    return 2 * tp / max(int(p.sum()) + int(t.sum()), 1)


def timed(fn, clock, repeats: int, budget_s: float = 20.0):
    """(fastest time, last result) of up to `repeats` runs, stopping once `budget_s` is spent."""
    times, out = [], None
    while len(times) < repeats and sum(times) < budget_s:
        start = clock()
        out = fn()
        times.append(clock() - start)
    return min(times), out


def one(method: str, k: int, args, out: Path) -> dict:
    """Run one method on one K in this process; the adjacency it finds goes to `out`."""
    x, truth = crowded_scene(k, args.frames)
    clock = time.perf_counter if args.device == "cuda" else time.process_time
    if method == "floor":
        seconds, cv = timed(lambda: all_pairs_floor(x), clock, args.repeats)
        adjacency = None
    else:
        import torch

        from structure_learning import infer_structure
        from structure_learning.inference.predictor import load_predictor

        torch.set_num_threads(args.threads)
        predictor = load_predictor("relational").to(args.device)
        if method == "dense":
            predictor.network.sparse_from = None
        seconds, result = timed(
            lambda: infer_structure(x, predictor=predictor), clock, args.repeats
        )
        adjacency = result.adjacency
        np.save(out, adjacency)
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 2**20  # KiB -> GiB
    row = {"method": method, "k": k, "seconds": seconds, "peak_gb": peak}
    if adjacency is not None:
        row["f1"] = f1(adjacency, truth)
    return row


def crossover(threads: int, ks=(11, 16, 22, 32, 44, 64), frames: int = 200) -> str:
    """Network time, dense against the edge list, at small K (one scene each, fastest of 3)."""
    import torch

    from structure_learning.inference.predictor import load_predictor

    torch.set_num_threads(threads)
    net = load_predictor("relational").network
    saved = net.sparse_from
    parts = []
    for k in ks:
        x = torch.from_numpy(crowded_scene(k, frames)[0].swapaxes(0, 1).astype(np.float32))[None]
        mask = torch.ones(1, k, dtype=torch.bool)
        row = []
        for sparse_from in (None, 0):
            net.sparse_from = sparse_from
            with torch.inference_mode():
                row.append(timed(lambda x=x, mask=mask: net(x, mask), time.process_time, 3)[0])
        parts.append(f"K={k} {row[0]:.3f}/{row[1]:.3f}")
    net.sparse_from = saved
    return f"crossover: dense/edge-list CPU s, SPARSE_FROM={saved}: " + ", ".join(parts)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--ks", type=int, nargs="+", default=[100, 200, 400, 800, 1000, 2000])
    parser.add_argument("--frames", type=int, default=200)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--threads", type=int, default=1, help="torch CPU threads")
    parser.add_argument("--device", default="cpu", help="cpu or cuda (wall seconds)")
    parser.add_argument(
        "--dense-up-to", type=int, default=200, help="largest K for the dense path (memory ~K^3)"
    )
    parser.add_argument("--one", nargs=2, metavar=("METHOD", "K"), help=argparse.SUPPRESS)
    parser.add_argument("--save", help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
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
    with tempfile.TemporaryDirectory() as tmp:
        for k in args.ks:
            methods = ["relational", "floor"] + (["dense"] if k <= args.dense_up_to else [])
            for method in methods:
                save = Path(tmp) / f"{method}_{k}.npy"
                cmd = [sys.executable, __file__, "--one", method, str(k), "--save", str(save)]
                done = subprocess.run(cmd + common, capture_output=True, text=True)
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
                line += f" {d['seconds']:>10.3f} {d['peak_gb']:>10.2f} {'yes' if same else 'NO':>5}"
            print(line, flush=True)
    print(crossover(args.threads))
    ks = [k for k in args.ks if 100 <= k <= 1000]
    t = [rows["relational", k]["seconds"] for k in ks]
    exponent = float(np.polyfit(np.log(ks), np.log(t), 1)[0]) if len(ks) > 1 else float("nan")
    if 1000 in args.ks:
        r, fl = rows["relational", 1000], rows["floor", 1000]
        print(f"ratio_k1000={r['seconds'] / fl['seconds']:.3f}")
    print(f"exponent={exponent:.2f}")
    if 1000 in args.ks:
        print(f"peak_gb_k1000={rows['relational', 1000]['peak_gb']:.2f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
