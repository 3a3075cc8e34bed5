"""The default model's projected weights reading the camera image as it is or rectified.

    python -m bench.diagnostics.unrectified [FILE.bvh] [--episodes 80]

For 2-D scenes that the cue sends to the projected weights, F1 with those weights reading the
rectified image (shipped) and the image as it is: the walk of FILE.bvh (default: the
development clip) in its front, side and 30 deg tilted views at several clip lengths and
frame rates, and the test parts of data/spatial_fixed_tilted_s3.h5,
data/spatial_dynamic_tilted.h5 and data/bodies_camera.h5 (noise 0 and 1 %).
"""

from __future__ import annotations

import argparse
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import torch

from bench import mocap
from bench.common import ROOT, load_model, noisy, pooled_scores, read_test_part
from structure_learning.data import transforms
from structure_learning.models import relational
from structure_learning.views import PROJECTED_FROM, planar_excess, rectify_plane

CLIP = Path("/work/shared/data/mocap/cmu_131_02.bvh")


def forward_reading(raw: bool):
    """Relational.forward with the projected weights reading raw or rectified images."""

    def forward(self, keypoints, mask):
        if self.config.view != "rectify" or keypoints.shape[-1] != 2 or self.training:
            return self._plain_forward(keypoints, mask)
        r = rectify_plane(keypoints, mask)
        if self.projected is None:
            return self._plain_forward(r, mask)
        far = planar_excess(r, mask) > PROJECTED_FROM
        out = keypoints.new_empty(mask.shape + mask.shape[-1:])
        if (~far).any():
            out[~far] = self._plain_forward(r[~far], mask[~far]).to(out.dtype)
        if far.any():
            src = keypoints if raw else r
            out[far] = self.projected._plain_forward(src[far], mask[far]).to(out.dtype)
        return out

    return forward


def both(pred, xs, truths) -> tuple[float, float]:
    shipped = relational.Relational.forward
    f1 = []
    try:
        for raw in (False, True):
            relational.Relational.forward = forward_reading(raw)
            f1.append(pooled_scores(pred.probabilities(xs), truths)["f1"])
    finally:
        relational.Relational.forward = shipped
    return f1[0], f1[1]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("bvh", nargs="?", default=str(CLIP))
    ap.add_argument("--episodes", type=int, default=80)
    args = ap.parse_args(argv)
    torch.set_num_threads(1)
    pred = load_model(None)
    print(f"{'input':44s} rectified    raw")
    for frames, fps, clips in [(200, 30, 3), (100, 30, 6), (400, 30, 2), (200, 60, 3)]:
        opts = SimpleNamespace(fps=fps, min_frames=pred.min_frames, frames=frames, clips=clips)
        fd = mocap.prepare_file(args.bvh, opts)
        k = len(fd["joints"])
        truth = np.zeros((k, k), bool)
        for a, b in fd["links"]:
            truth[a, b] = truth[b, a] = True
        links = np.array(fd["links"])
        for view in ("front", "side", "tilt30"):
            for sigma in (0.0, 0.01):
                xs = []
                for ci, x in enumerate(fd["clips"]):
                    up = mocap.up_axis(x, fd["joints"], "auto")
                    img = mocap.view_images(x, mocap.subject_axes(x, fd["joints"], up, "subject"))
                    img = img[view]
                    if sigma:
                        scale = transforms.mean_link_length(img, links)
                        img = transforms.add_noise(img, sigma, scale, np.random.default_rng(ci))
                    xs.append(img)
                r, w = both(pred, xs, [truth] * len(xs))
                name = f"walk {frames} frames {fps:g} Hz {view} {sigma:g}"
                print(f"{name:44s} {r:9.4f} {w:6.4f}", flush=True)
    for stem in ("spatial_fixed_tilted_s3", "spatial_dynamic_tilted", "bodies_camera"):
        path = ROOT / "data" / f"{stem}.h5"
        if not path.is_file():
            print(f"{stem}: no such file; skipped")
            continue
        scenes = read_test_part(path, "unseen", args.episodes)
        for sigma in (0.0, 0.01):
            r, w = both(pred, [noisy(s, sigma) for s in scenes], [s.adjacency for s in scenes])
            print(f"{stem + ' ' + format(sigma, 'g'):44s} {r:9.4f} {w:6.4f}", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
