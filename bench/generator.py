"""Generator speed: recorded frames/s on one core against a bare MuJoCo Jacobian loop, same arm.

    python -m bench.generator [--rounds 5] [--make-dataset]

Both rates are measured in this run, in alternation, on the same 5-link arm (family parallel5,
plain tip, fixed lengths), in CPU seconds of this process (other jobs on the machine count
against neither side): the generator makes whole episodes (drawing, tracking, checks,
permutation) in batches as `make dataset` does, on one core; the bare loop calls
mj_kinematics, mj_comPos and mj_jacSite once per frame. Each round measures both back to back.
Figures: `generator_fps=`, `bare_fps=` (medians over the rounds) and `ratio=` (the median of
the rounds' generator / bare ratios; target >= 0.2). With --make-dataset also
`make_dataset_wall_s=`, the wall time of `make dataset` (all four files; target <= 60 s).
"""

from __future__ import annotations

import os
import subprocess
import time

import mujoco
import numpy as np

from arms.build import compile_scene
from arms.episodes import Settings, Task, generate
from arms.families import blueprint, draw_dimensions, get_family
from bench.common import CLOCKS, ROOT, figure, parser

FAMILY, EE = "parallel5", "tip"
CLOCK = CLOCKS["cpu"]


def generator_fps(episodes: int, batch: int, T: int, seed: int) -> float:
    """One task of a worker, as `make dataset` runs it: `episodes` in rounds of `batch`."""
    st = Settings(T=T)
    tasks = [Task(i, ((FAMILY, EE),), seed + i) for i in range(episodes)]
    t0 = CLOCK()
    generate(tasks, st, batch=batch)
    return episodes * T / (CLOCK() - t0)


def bare_fps(frames: int) -> float:
    fam = get_family(FAMILY)
    bp = blueprint(fam, EE, draw_dimensions(fam, np.random.default_rng(0), 0.2, 0.4))
    sm = compile_scene([bp], np.zeros((1, 3)), dynamic=False)
    m, d = sm.model, sm.data
    jac = np.zeros((3, m.nv))
    site = sm.tip_sites[0]
    d.qpos[:] = np.random.default_rng(0).uniform(-1, 1, m.nq)
    kin, com, jsite = mujoco.mj_kinematics, mujoco.mj_comPos, mujoco.mj_jacSite
    t0 = CLOCK()
    for _ in range(frames):
        kin(m, d)
        com(m, d)
        jsite(m, d, jac, None, site)
    return frames / (CLOCK() - t0)


def main(argv: list[str] | None = None) -> int:
    ap = parser("bench.generator", __doc__)
    ap.add_argument("--rounds", type=int, default=5, help="alternating measurements of each")
    ap.add_argument("--batch", type=int, default=100, help="episodes tracked in lockstep")
    ap.add_argument("--chunk", type=int, default=250, help="episodes per round (a worker's task)")
    ap.add_argument("--T", type=int, default=200)
    ap.add_argument("--make-dataset", action="store_true", help="also time `make dataset`")
    args = ap.parse_args(argv)
    if min(args.rounds, args.batch, args.chunk, args.T) < 1:
        ap.error("--rounds, --batch, --chunk and --T take whole numbers from 1")
    if args.make_dataset:
        t0 = time.perf_counter()
        subprocess.run(["make", "dataset"], check=True, cwd=ROOT, env={**os.environ})
        figure("make_dataset_wall_s", time.perf_counter() - t0, ".1f")
    # compile the models of a round once, outside the clock, as a long run would
    generate(
        [Task(-1 - i, ((FAMILY, EE),), 1 + i) for i in range(args.batch + 10)], Settings(T=args.T)
    )
    # interleave the two measurements so that a busy machine hurts both alike
    gen, bare = [], []
    for k in range(args.rounds):
        bare.append(bare_fps(args.chunk * args.T))
        gen.append(generator_fps(args.chunk, args.batch, args.T, seed=10_000 * (k + 1)))
    print(f"arm={FAMILY}/{EE} T={args.T} episodes/round={args.chunk} batch={args.batch}")
    print(f"rounds: generator fps {[round(x) for x in gen]}, bare fps {[round(x) for x in bare]}")
    print("(recorded frames/s on one core; bare: mj_kinematics + mj_comPos + mj_jacSite a frame)")
    figure("generator_fps", float(np.median(gen)), ".0f")
    figure("bare_fps", float(np.median(bare)), ".0f")
    figure("ratio", float(np.median([x / y for x, y in zip(gen, bare)])), ".3f")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
