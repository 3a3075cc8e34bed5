"""Generator speed: recorded frames/s on one core vs a bare MuJoCo Jacobian loop, same arm.

    .venv/bin/python bench/generator.py [--rounds 5] [--make-dataset]

Both rates are measured in this run on the same 5-link arm (family parallel5, plain tip, fixed
lengths): the generator makes whole episodes (drawing, tracking, checks, permutation) in
batches as `make dataset` does, on one core; the bare loop calls mj_kinematics, mj_comPos and
mj_jacSite once per frame. The last line is `ratio=<generator fps / bare fps>` (target >= 0.2).
With --make-dataset it also times `make dataset` (all four files; target <= 60 s).
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import time

import mujoco
import numpy as np

from arms.build import compile_scene
from arms.episodes import Settings, Task, generate
from arms.families import blueprint, draw_dimensions, get_family

FAMILY, EE = "parallel5", "tip"


def clock() -> float:
    """CPU time of this process: on a shared machine it counts only what this run did."""
    return time.process_time()


def generator_fps(episodes: int, batch: int, T: int, seed: int) -> float:
    """One task of a worker, as `make dataset` runs it: `episodes` in rounds of `batch`."""
    st = Settings(T=T)
    tasks = [Task(i, ((FAMILY, EE),), seed + i) for i in range(episodes)]
    t0 = clock()
    generate(tasks, st, batch=batch)
    return episodes * T / (clock() - t0)


def bare_fps(frames: int) -> float:
    fam = get_family(FAMILY)
    bp = blueprint(fam, EE, draw_dimensions(fam, np.random.default_rng(0), 0.2, 0.4))
    sm = compile_scene([bp], np.zeros((1, 3)), dynamic=False)
    m, d = sm.model, sm.data
    jac = np.zeros((3, m.nv))
    site = sm.tip_sites[0]
    d.qpos[:] = np.random.default_rng(0).uniform(-1, 1, m.nq)
    kin, com, jsite = mujoco.mj_kinematics, mujoco.mj_comPos, mujoco.mj_jacSite
    t0 = clock()
    for _ in range(frames):
        kin(m, d)
        com(m, d)
        jsite(m, d, jac, None, site)
    return frames / (clock() - t0)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rounds", type=int, default=5, help="alternating measurements of each")
    ap.add_argument("--batch", type=int, default=100, help="episodes tracked in lockstep")
    ap.add_argument("--chunk", type=int, default=250, help="episodes per round (a worker's task)")
    ap.add_argument("--T", type=int, default=200)
    ap.add_argument("--make-dataset", action="store_true", help="also time `make dataset`")
    args = ap.parse_args()
    if args.make_dataset:
        t0 = time.perf_counter()
        subprocess.run(["make", "dataset"], check=True, env={**os.environ})
        print(f"make_dataset_wall_s={time.perf_counter() - t0:.1f}")
    # interleave the two measurements so that a busy machine hurts both alike
    gen, bare = [], []
    # compile the models of a round once, outside the clock, as a long run would
    generate(
        [Task(-1 - i, ((FAMILY, EE),), 1 + i) for i in range(args.batch + 10)], Settings(T=args.T)
    )
    for k in range(args.rounds):
        bare.append(bare_fps(args.chunk * args.T))
        gen.append(generator_fps(args.chunk, args.batch, args.T, seed=10_000 * (k + 1)))
    # each round measures both back to back: the median of the per-round ratios is the figure
    ratios = [x / y for x, y in zip(gen, bare)]
    g, b = float(np.median(gen)), float(np.median(bare))
    print(f"rounds: generator_fps={[round(x) for x in gen]} bare_fps={[round(x) for x in bare]}")
    print(f"arm={FAMILY}/{EE} T={args.T} episodes/round={args.chunk} batch={args.batch}")
    print(f"generator_fps={g:.0f}  (median; recorded frames/s, one core)")
    print(f"bare_fps={b:.0f}  (median; mj_kinematics + mj_comPos + mj_jacSite per frame)")
    print(f"ratio={float(np.median(ratios)):.3f}")
    sys.stdout.flush()


if __name__ == "__main__":
    main()
