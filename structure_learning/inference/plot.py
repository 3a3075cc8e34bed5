"""The picture of an inferred structure: `structure-learning predict --plot PICTURE.png`."""

from __future__ import annotations

from pathlib import Path

import numpy as np


def plot_structure(result, keypoints: np.ndarray, path, title: str | None = None) -> None:
    """Draw the skeleton over the first frame with each keypoint's trail, links shaded by
    probability (pairs just under the threshold dashed), and save it to `path` (PNG, SVG...).

    result: an `api.StructureResult`; keypoints: the clean [T, K, 2] it was inferred from.
    The folder of `path` is made if it does not exist.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.collections import LineCollection

    x = np.asarray(keypoints)
    k = x.shape[1]
    p = result.probabilities
    cmap = plt.get_cmap("viridis_r")  # dark = probable, so links stand out on white
    fig, ax = plt.subplots(figsize=(6.4, 5.6), dpi=110)
    for i in range(k):  # trails: one line per keypoint
        ax.plot(x[:, i, 0], x[:, i, 1], color="0.75", lw=0.8, zorder=1)
    first = x[0]
    iu, ju = np.triu_indices(k, 1)
    pu = p[iu, ju]
    links = result.adjacency[iu, ju] > 0  # no link between two keypoints that stand still
    near = (pu >= 0.5 * result.threshold) & ~links
    if near.any():
        segs = np.stack([first[iu[near]], first[ju[near]]], 1)
        ax.add_collection(
            LineCollection(segs, colors=cmap(pu[near]), linestyles="--", lw=1.0, zorder=2)
        )
    if links.any():
        segs = np.stack([first[iu[links]], first[ju[links]]], 1)
        ax.add_collection(LineCollection(segs, colors=cmap(pu[links]), lw=3.0, zorder=3))
    oid = getattr(result, "object_id", None)
    colours = "crimson" if oid is None else plt.get_cmap("tab10")(np.asarray(oid) % 10)
    ax.scatter(first[:, 0], first[:, 1], s=30, c=colours, zorder=4)
    if k <= 40:
        for i, name in enumerate(result.names):
            ax.annotate(name, first[i], xytext=(4, 4), textcoords="offset points", fontsize=8)
    sm = plt.cm.ScalarMappable(cmap=cmap, norm=plt.Normalize(0, 1))
    fig.colorbar(sm, ax=ax, label="link probability", shrink=0.8)
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x")
    ax.set_ylabel("y")
    ax.set_title(
        title or f"{result.model}: {len(result.edges)} links (solid: p >= {result.threshold:g})",
        fontsize=10,
    )
    fig.tight_layout()
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path)
    plt.close(fig)
