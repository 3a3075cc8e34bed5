"""Where the untrained transformer starts: how alike it makes the keypoints of a scene.

    python bench/transformer_start.py [OVERRIDE ...]    # e.g. model.net.embed_norm=false

Composes the train config (`experiment=table_5_2 model=transformer kinematics=fixed seed=0`
and the overrides), builds its DataModule and the untrained network at that seed, and reads one
validation batch (64 scenes). Prints, stage by stage (the keypoint embedding, its projection,
the embedding norm where the config has one, the encoder, the head's vectors), the mean and the
lowest cosine between two keypoints of one scene and the size of what is left once the scene's
mean is taken off (|h - mean| / |h|); then the logits' spread over a scene's pairs (near 0: every
pair starts at the same logit, s + b), and where the scaled input signals lie in [-1, 1]
(docs/results.md, "The transformer's start").
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import torch
from hydra import compose, initialize_config_dir

ROOT = Path(__file__).resolve().parent.parent
BASE = ["experiment=table_5_2", "model=transformer", "kinematics=fixed", "seed=0"]


def _stage(name: str, h: torch.Tensor, mask: torch.Tensor) -> None:
    k = mask.shape[1]
    iu = torch.triu_indices(k, k, 1)
    pairs = mask[:, iu[0]] & mask[:, iu[1]]
    u = torch.nn.functional.normalize(h, dim=-1)
    cos = (u @ u.transpose(1, 2))[:, iu[0], iu[1]][pairs]
    w = mask[..., None].to(h.dtype)
    mean = (h * w).sum(1, keepdim=True) / w.sum(1, keepdim=True)
    rest = ((h - mean).norm(dim=-1)[mask] / h.norm(dim=-1)[mask]).mean()
    print(
        f"{name:12s} cos mean {cos.mean():8.5f}  lowest {cos.min():8.5f}  |h - mean| / |h| {rest:.4f}"
    )


def main(argv: list[str] | None = None) -> int:
    overrides = list(sys.argv[1:] if argv is None else argv)
    from hydra.errors import HydraException

    from structure_learning.training.run import build_datamodule, build_module

    try:
        with initialize_config_dir(config_dir=str(ROOT / "conf"), version_base="1.3"):
            cfg = compose("train", overrides=[*BASE, f"paths.data_dir={ROOT / 'data'}", *overrides])
    except HydraException as err:
        print(f"bench/transformer_start.py: {str(err).splitlines()[0]}", file=sys.stderr)
        return 2
    dm = build_datamodule(cfg)
    if not dm.path.is_file():
        print(f"bench/transformer_start.py: no {dm.path} (make dataset); skipped")
        return 0
    torch.set_num_threads(1)
    dm.setup()
    import lightning as L

    L.seed_everything(int(cfg.seed), workers=True, verbose=False)
    module = build_module(cfg, dm)
    net = module.net.eval()
    # the network's own forward pass, read stage by stage
    seen: dict[str, torch.Tensor] = {}

    def keep(name: str, which: str = "output"):
        def hook(_module, inputs, output):
            seen[name] = inputs[0] if which == "input" else output

        return hook

    stages = [("embedding", net.proj, "input"), ("projection", net.proj, "output")]
    if net.embed_norm is not None:
        stages.append(("embed norm", net.embed_norm, "output"))
    if net.encoder is not None:
        stages.append(("encoder", net.encoder, "output"))
    stages.append(("head vectors", net.head.proj, "output"))
    for name, part, which in stages:
        part.register_forward_hook(keep(name, which))
    batch = next(iter(dm.val_dataloader()))
    mask = batch["mask"]
    print(f"{' '.join(BASE + overrides)}: {mask.shape[0]} validation scenes, untrained")
    with torch.no_grad():
        logits = module(batch)
    for name, _part, _which in stages:
        _stage(name, seen[name], mask)
        if name == "projection":
            h = seen[name]
            print(
                f"{'':12s} |projection| {h.norm(dim=-1)[mask].mean():.3f} (a layer norm's: "
                f"{h.shape[-1] ** 0.5:.1f})"
            )
    k = mask.shape[1]
    iu = torch.triu_indices(k, k, 1)
    pairs = mask[:, iu[0]] & mask[:, iu[1]]
    lg = logits[:, iu[0], iu[1]].masked_fill(~pairs, float("nan")).numpy()
    print(
        f"logits: mean {np.nanmean(lg):.2f}, spread over a scene's pairs "
        f"{np.nanmean(np.nanstd(lg, axis=1)):.3f}, share above 0 "
        f"{np.nanmean(np.where(np.isnan(lg), np.nan, lg > 0)):.2f}"
    )
    for name in ("xy", "jerk", "psd"):
        x = batch[name][mask].flatten().numpy()
        q = np.percentile(x, [1, 50, 99])
        print(
            f"input {name:5s} 1 / 50 / 99 % quantiles {q[0]:6.3f} {q[1]:6.3f} {q[2]:6.3f}  "
            f"std {x.std():.3f}"
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
