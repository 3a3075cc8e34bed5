"""The figures of the report (thesis Fig. 5.1-5.4), drawn from runs' predictions.h5 files,
and the PSD RMSE of keypoint pairs that Fig. 5.3 shows.

Each function takes plain paths and arrays and writes one PNG; none uses pyplot's global state
(figures are `matplotlib.figure.Figure` objects on the Agg canvas), so they run headless.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.ticker import MaxNLocator

from structure_learning.features import FeatureConfig, episode_features, fit_ranges
from structure_learning.metrics import miss_rate_by_length
from structure_learning.training.runs import read_predictions

DPI = 110
#: link colours: right, false (predicted, not there), missed (there, not predicted)
TRUE_LINK, FALSE_LINK, MISSED_LINK = "#2a9d3f", "#d62728", "#ff9f1c"


def pick_episodes(
    episode_lists: Sequence[np.ndarray], kinds: dict[int, tuple[str, str]], n: int
) -> list[int]:
    """Up to `n` episode ids present in every list, sorted: first one of each structure family,
    then one of each (family, sub-structure), then any (`kinds`: id -> (family, sub-structure))."""
    common = set(int(e) for e in episode_lists[0])
    for lst in episode_lists[1:]:
        common &= set(int(e) for e in lst)
    ordered = sorted(common)
    picked: list[int] = []
    for key in (lambda e: kinds.get(e, ("", ""))[0], lambda e: kinds.get(e, ("", "")), None):
        taken = {key(e) for e in picked} if key else set()
        for e in ordered:
            if len(picked) == n:
                return sorted(picked)
            if e in picked or (key and key(e) in taken):
                continue
            picked.append(e)
            if key:
                taken.add(key(e))
    return sorted(picked)


def _draw_skeleton(ax, xy, object_id, true_adj, pred_adj=None) -> None:
    """Keypoints `xy` [K, 2] and links; with `pred_adj`, right, false and missed links."""
    k = xy.shape[0]
    for i in range(k):
        for j in range(i + 1, k):
            t = bool(true_adj[i, j])
            p = t if pred_adj is None else bool(pred_adj[i, j])
            if not (t or p):
                continue
            if pred_adj is None:
                style = dict(color="0.15", lw=2.0, ls="-")
            elif t and p:
                style = dict(color=TRUE_LINK, lw=2.0, ls="-")
            elif p:
                style = dict(color=FALSE_LINK, lw=1.4, ls="--")
            else:
                style = dict(color=MISSED_LINK, lw=2.4, ls=":")
            ax.plot(xy[[i, j], 0], xy[[i, j], 1], zorder=1, **style)
    colours = np.array(["C0", "C1", "C2", "C4", "C5", "C6"], dtype=object)
    ax.scatter(xy[:, 0], xy[:, 1], s=16, c=list(colours[np.maximum(object_id, 0) % 6]), zorder=2)
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xticks([])
    ax.set_yticks([])


def sample_predictions_figure(
    entries: Sequence[tuple[str, Path]], out: Path, title: str, n_episodes: int = 4
) -> Path | None:
    """True and predicted skeletons of the same test episodes, one row per model (Fig. 5.1/5.2).

    `entries` are (label, predictions.h5) pairs; the skeleton is drawn at the first frame.
    Only runs tested on the same dataset file as the first are drawn. Returns None when the
    runs share no test episode.
    """
    names = ("episode", "probs", "adjacency", "n_keypoints", "object_id")
    preds = [(label, read_predictions(p, names)) for label, p in entries]
    # episode ids only mean the same episode within one dataset file
    keep = [i for i, (_, p) in enumerate(preds) if p["dataset"] == preds[0][1]["dataset"]]
    preds, entries = [preds[i] for i in keep], [entries[i] for i in keep]
    first = {**preds[0][1], **read_predictions(entries[0][1], ("structure", "substructure"))}
    kinds = {
        int(e): (str(a), str(b))
        for e, a, b in zip(first["episode"], first["structure"], first["substructure"])
    }
    episodes = pick_episodes([p["episode"] for _, p in preds], kinds, n_episodes)
    if not episodes:
        return None
    rows = [int(np.flatnonzero(first["episode"] == e)[0]) for e in episodes]
    # only the rows drawn, at one frame
    poses = read_predictions(entries[0][1], ("keypoints",), rows)["keypoints"][:, 0]
    fig = Figure(figsize=(2.3 * len(episodes), 2.1 * (len(preds) + 1) + 0.6))
    axes = fig.subplots(len(preds) + 1, len(episodes), squeeze=False)
    for c, (e, row, pose) in enumerate(zip(episodes, rows, poses)):
        k = int(first["n_keypoints"][row])
        xy, oid = pose[:k], first["object_id"][row, :k]
        truth = first["adjacency"][row, :k, :k]
        _draw_skeleton(axes[0, c], xy, oid, truth)
        axes[0, c].set_title(f"episode {e}\n{kinds[e][0]}/{kinds[e][1]}", fontsize=8)
        for r, (_, p) in enumerate(preds, start=1):
            i = int(np.flatnonzero(p["episode"] == e)[0])
            pred = p["probs"][i, :k, :k] >= p["threshold"]
            _draw_skeleton(axes[r, c], xy, oid, truth, pred)
    axes[0, 0].set_ylabel("ground truth", fontsize=9)
    for r, (label, _) in enumerate(preds, start=1):
        axes[r, 0].set_ylabel(label, fontsize=9)
    handles = [
        Line2D([], [], color=TRUE_LINK, lw=2, label="predicted, true"),
        Line2D([], [], color=FALSE_LINK, lw=1.4, ls="--", label="false link"),
        Line2D([], [], color=MISSED_LINK, lw=2.4, ls=":", label="missed link"),
    ]
    fig.legend(handles=handles, loc="lower center", ncol=3, fontsize=8, frameon=False)
    fig.suptitle(title, fontsize=10)
    fig.tight_layout(rect=(0, 0.04, 1, 0.97))
    fig.savefig(out, dpi=DPI)
    return out


def pair_psd_rmse(
    keypoints: np.ndarray,
    adjacency: np.ndarray,
    n_keypoints: np.ndarray,
    config: FeatureConfig | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """RMSE over frequency between the PSD signals of every valid pair i < j of every episode.

    The PSDs are the models' frequency inputs (`structure_learning.features`, default config,
    the Welch segment shortened to the episode where it is longer; `scaling: dataset` without
    fitted ranges fits them on these episodes, as training fits them on its own).
    keypoints [N, T, K_max, 2], adjacency [N, K_max, K_max], n_keypoints [N]
    -> rmse [P, 2] (x and y coordinate) and linked [P] (adjacency of the pair, 0 or 1).
    """
    config = config or FeatureConfig()
    t = keypoints.shape[1]
    config = dataclasses.replace(config, nperseg=min(config.nperseg, t), cache="none")
    if config.scaling == "dataset" and config.fitted_ranges is None:
        ranges = fit_ranges(keypoints, n_keypoints, config)
        config = dataclasses.replace(config, fitted_ranges=ranges)
    psd = episode_features(keypoints, n_keypoints, config)["psd"]  # [N, K, F, 2]
    rmse, linked = [], []
    for n in range(keypoints.shape[0]):
        k = int(n_keypoints[n])
        i, j = np.triu_indices(k, 1)
        rmse.append(np.sqrt(np.mean((psd[n, i] - psd[n, j]) ** 2, axis=1)))  # [P_n, 2]
        linked.append(adjacency[n, i, j].astype(np.int8))
    if not rmse:
        return np.zeros((0, 2)), np.zeros(0, dtype=np.int8)
    return np.concatenate(rmse), np.concatenate(linked)


def psd_rmse_figure(predictions: Path, out: Path, title: str, bins: int = 40) -> Path | None:
    """Distribution of the RMSE between keypoints' Welch PSDs, linked vs unlinked (Fig. 5.3)."""
    p = read_predictions(predictions, ("keypoints", "adjacency", "n_keypoints"))
    rmse, linked = pair_psd_rmse(p["keypoints"], p["adjacency"], p["n_keypoints"])
    if rmse.shape[0] == 0 or linked.all() or not linked.any():
        return None
    fig = Figure(figsize=(8.0, 3.2))
    axes = fig.subplots(1, 2)
    for c, (ax, coord) in enumerate(zip(axes, ("x", "y"))):
        edges = np.histogram_bin_edges(rmse[:, c], bins=bins)
        for value, colour in ((0, "C0"), (1, "C3")):
            ax.hist(
                rmse[linked == value, c],
                bins=edges,
                density=True,
                alpha=0.55,
                color=colour,
                label=f"y_true = {value} (n={int((linked == value).sum())})",
            )
        ax.set_xlabel(f"RMSE between the {coord}-coordinate PSDs of a pair")
        ax.set_ylabel("density")
        ax.legend(fontsize=8)
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    fig.savefig(out, dpi=DPI)
    return out


def _true_link_lengths(predictions: Path) -> np.ndarray:
    """Mean length of every true link of the test episodes [L]."""
    p = read_predictions(predictions, ("links", "link_mean_length"))
    return p["link_mean_length"][p["links"][..., 0] >= 0].astype(float)


def missed_by_length_figure(
    entries: Sequence[tuple[str, Sequence[Path]]], out: Path, title: str, n_bins: int = 8
) -> tuple[Path, dict] | None:
    """Percentage of true links missed per link-length bin, one line per model (Fig. 5.4).

    `entries` are (label, predictions of each seed). The equal-width bins span every true
    link's mean length and are shared by all lines; each seed gets its miss rate per bin
    (`metrics.miss_rate_by_length`) and the line is their mean. Returns the figure and the
    numbers drawn: {"edges": [...], label: {"miss_rate": [...], "n_links": [...]}}.
    """
    lengths = np.concatenate([_true_link_lengths(p) for _, paths in entries for p in paths])
    lengths = lengths[np.isfinite(lengths)]
    if lengths.size == 0:
        return None
    lo, hi = float(lengths.min()), float(lengths.max())
    edges = np.linspace(lo, hi if hi > lo else lo + 1e-9, n_bins + 1)
    centres = 0.5 * (edges[:-1] + edges[1:])
    fig = Figure(figsize=(6.4, 3.8))
    ax = fig.subplots()
    numbers: dict = {"edges": edges.tolist()}
    for label, paths in entries:
        rates, counts = [], np.zeros(n_bins, dtype=int)
        for path in paths:
            p = read_predictions(path, ("probs", "links", "link_mean_length"))
            rows = miss_rate_by_length(
                p["probs"], p["links"], p["link_mean_length"], edges, float(p["threshold"])
            )
            rates.append([np.nan if r["miss_rate"] is None else r["miss_rate"] for r in rows])
            counts += np.array([r["n_links"] for r in rows], dtype=int)
        rates = np.array(rates, dtype=float)
        seen = ~np.isnan(rates).all(axis=0)  # a bin no seed has links in stays empty
        mean = np.full(n_bins, np.nan)
        mean[seen] = np.nanmean(rates[:, seen], axis=0)
        ax.plot(centres, 100 * mean, marker="o", label=f"{label} (seeds: {len(paths)})")
        numbers[label] = {
            "miss_rate": [None if np.isnan(v) else float(v) for v in mean],
            "n_links": counts.tolist(),
        }
    ax.set_xlabel("link length (mean over the episode, m)")
    ax.set_ylabel("true links missed (%)")
    ax.set_ylim(bottom=0)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    ax.set_title(title, fontsize=10)
    fig.tight_layout()
    fig.savefig(out, dpi=DPI)
    return out, numbers


def val_f1_figure(
    entries: Sequence[tuple[str, np.ndarray, np.ndarray, np.ndarray]], out: Path, title: str
) -> Path | None:
    """Validation F1 against epoch, one line per model: (label, epochs, mean, std over seeds)."""
    entries = [e for e in entries if len(e[1])]
    if not entries:
        return None
    fig = Figure(figsize=(6.4, 3.8))
    ax = fig.subplots()
    for label, epochs, mean, std in entries:
        (line,) = ax.plot(epochs, 100 * mean, marker=".", label=label)
        ax.fill_between(
            epochs, 100 * (mean - std), 100 * (mean + std), color=line.get_color(), alpha=0.15
        )
    ax.set_xlabel("epoch")
    ax.xaxis.set_major_locator(MaxNLocator(integer=True))
    ax.set_ylabel("validation F1 (%)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    ax.set_title(title, fontsize=10)
    fig.tight_layout()
    fig.savefig(out, dpi=DPI)
    return out
