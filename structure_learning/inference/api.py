"""The Python API: `infer_structure(keypoints, model=..., threshold=...)` -> `StructureResult`.

    >>> from structure_learning import infer_structure
    >>> result = infer_structure(keypoints)            # keypoints [T, K, 2] or [T, K, 3]
    >>> result.adjacency, result.probabilities, result.edges
    >>> results = infer_structure([ep1, ep2, ep3])     # a list (or [N, T, K, D]) -> list

Episodes of one shape are run through the model together, so a batch costs far less than the
same episodes one by one. Input rules and clean-up: `structure_learning.inference.predictor`.

Keypoints that stand still (moving no more than their own frame-to-frame jitter) show nothing
about the links between them: such a pair's probability is at most `NO_EVIDENCE` and it is
never a link, at any threshold; the result names them (`still`) and warns.
"""

from __future__ import annotations

import json
import warnings
from dataclasses import dataclass, field

import numpy as np

RESULT_FORMAT = "structure-learning-prediction"
RESULT_FORMAT_VERSION = 1
#: the most a pair of two still keypoints gets: its motion says nothing for or against a link
NO_EVIDENCE = 0.5


class StructureWarning(UserWarning):
    """Something about the input that the result should be read with (missing values...)."""


@dataclass
class StructureResult:
    """The inferred structure of one episode.

    probabilities: float [K, K], symmetric, zero diagonal. adjacency: uint8 [K, K], 1 where
    the probability is at least `threshold`, except between two keypoints that both stand
    still. names: K keypoint names. still: bool [K], the keypoints that move no more than their
    own jitter (None: not measured).
    """

    names: list[str]
    probabilities: np.ndarray
    threshold: float
    model: str
    checkpoint: str | None = None
    checkpoint_sha256: str | None = None
    warnings: list[str] = field(default_factory=list)
    object_id: np.ndarray | None = None
    still: np.ndarray | None = None

    @property
    def adjacency(self) -> np.ndarray:
        a = (self.probabilities >= self.threshold).astype(np.uint8)
        if self.still is not None:  # no evidence between two still keypoints
            s = np.asarray(self.still, dtype=bool)
            a[s[:, None] & s[None, :]] = 0
        np.fill_diagonal(a, 0)
        return a

    @property
    def edges(self) -> list[tuple[int, int, float]]:
        """Predicted links (i, j, probability) with i < j, most probable first."""
        i, j = np.nonzero(np.triu(self.adjacency, 1))
        p = self.probabilities[i, j]
        order = np.argsort(-p, kind="stable")
        return [(int(i[o]), int(j[o]), float(p[o])) for o in order]

    def uncertain_pairs(self, n: int = 5, within: float = 0.4) -> list[tuple[int, int, float]]:
        """Up to n pairs (i, j, probability) whose probability is within `within` of the
        threshold, closest first."""
        i, j = np.triu_indices(len(self.names), 1)
        p = self.probabilities[i, j]
        gap = np.abs(p - self.threshold)
        order = np.argsort(gap, kind="stable")[:n]
        return [(int(i[o]), int(j[o]), float(p[o])) for o in order if gap[o] <= within]

    def to_dict(self) -> dict:
        """The JSON document of `structure-learning predict --out`."""
        return {
            "format": RESULT_FORMAT,
            "format_version": RESULT_FORMAT_VERSION,
            "model": self.model,
            "checkpoint": self.checkpoint,
            "checkpoint_sha256": self.checkpoint_sha256,
            "threshold": self.threshold,
            "names": list(self.names),
            "object_id": None if self.object_id is None else [int(v) for v in self.object_id],
            "adjacency": self.adjacency.astype(int).tolist(),
            "probabilities": np.round(self.probabilities, 6).tolist(),
            "edges": [
                {
                    "source": self.names[i],
                    "target": self.names[j],
                    "i": i,
                    "j": j,
                    "probability": round(p, 6),
                }
                for i, j, p in self.edges
            ],
            "still_keypoints": []
            if self.still is None
            else [n for n, s in zip(self.names, self.still) if s],
            "warnings": list(self.warnings),
        }

    def summary(self, n_uncertain: int = 5, max_edges: int = 25, warnings: bool = True) -> str:
        """A few lines for people: the links, the most uncertain pairs and (unless `warnings`
        is false) the warnings the result should be read with."""
        k = len(self.names)
        edges = self.edges
        lines = [
            f"model {self.model}: {k} keypoints, {len(edges)} links at threshold {self.threshold:g}"
        ]
        for i, j, p in edges[:max_edges]:
            lines.append(f"  {self.names[i]} - {self.names[j]}  p={p:.3f}")
        if len(edges) > max_edges:
            lines.append(f"  ... and {len(edges) - max_edges} more (all of them: --out JSON)")
        uncertain = self.uncertain_pairs(n_uncertain)
        lines.append("most uncertain pairs:" if uncertain else "most uncertain pairs: none")
        for i, j, p in uncertain:
            lines.append(f"  {self.names[i]} - {self.names[j]}  p={p:.3f}")
        if warnings:
            lines += [f"warning: {message}" for message in self.warnings]
        return "\n".join(lines)

    def to_json(self, extra: dict | None = None) -> str:
        """`to_dict` (plus `extra` keys) as JSON text, one matrix row per line."""
        doc = {**self.to_dict(), **(extra or {})}
        parts = []
        for key, value in doc.items():
            if key in ("adjacency", "probabilities"):
                rows = ",\n  ".join(json.dumps(r) for r in value)
                text = f"[\n  {rows}\n ]" if value else "[]"
            elif key == "edges":
                rows = ",\n  ".join(json.dumps(e) for e in value)
                text = f"[\n  {rows}\n ]" if value else "[]"
            else:
                text = json.dumps(value)
            parts.append(f" {json.dumps(key)}: {text}")
        return "{\n" + ",\n".join(parts) + "\n}\n"


def _as_episodes(keypoints) -> tuple[list, bool]:
    """(episodes, batched): a list/tuple or a 4-D array is a batch."""
    if isinstance(keypoints, (list, tuple)):
        if not keypoints or np.ndim(keypoints[0]) == 3:
            return list(keypoints), True
        return [keypoints], False
    arr = np.asarray(keypoints)
    if arr.ndim == 4:
        return list(arr), True
    return [arr], False


def infer_structure(
    keypoints,
    model: str | None = None,
    threshold: float = 0.5,
    names: list[str] | None = None,
    checkpoint: str | None = None,
    predictor=None,
):
    """Infer which keypoints are linked.

    keypoints: [T, K, 2] (x-y, e.g. image coordinates) or [T, K, 3] (x-y-z) for one episode,
    or a list of them / an array [N, T, K, D] for many.
    model: a name from `structure-learning models`; None takes the default, the shipped
    `relational` model (`rigidity`, which needs no training, where it is absent).
    checkpoint: a packaged model file instead of `model`. threshold: the probability at which
    a pair counts as linked. names: keypoint names (one episode, or shared by all).
    Returns a StructureResult, or a list of them for a batch. Raises InputError (a
    ValueError) with a one-line message for unusable input.
    """
    from structure_learning.inference.predictor import load_predictor, prepare_episode
    from structure_learning.inference.readers import InputError

    if not 0.0 <= float(threshold) <= 1.0:
        raise InputError(f"threshold must be a probability in [0, 1]; got {threshold}")
    predictor = predictor or load_predictor(model=model, checkpoint=checkpoint)
    episodes, batched = _as_episodes(keypoints)
    if not episodes:
        return []
    clean, notes, stills = [], [], []
    for n, e in enumerate(episodes):
        try:
            x, w, still = prepare_episode(e, names, predictor.min_frames)
        except InputError as err:
            if batched:
                raise InputError(f"episode {n}: {err}") from None
            raise
        clean.append(x)
        notes.append(w)
        stills.append(still)
    probs = predictor.probabilities(clean)
    results = []
    for x, p, w, still in zip(clean, probs, notes, stills):
        for message in w:
            warnings.warn(message, StructureWarning, stacklevel=2)
        p = np.array(p, dtype=np.float64)
        both = still[:, None] & still[None, :]
        p[both] = np.minimum(p[both], NO_EVIDENCE)
        results.append(
            StructureResult(
                names=list(names) if names is not None else [str(i) for i in range(x.shape[1])],
                probabilities=p,
                threshold=float(threshold),
                model=predictor.name,
                checkpoint=predictor.checkpoint,
                checkpoint_sha256=predictor.sha256,
                warnings=w,
                still=still,
            )
        )
    return results if batched else results[0]
