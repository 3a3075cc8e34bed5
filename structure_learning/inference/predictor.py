"""From a user's keypoints to link probabilities: input checks, clean-up, the models that run.

    prepare_keypoints(keypoints [T, K, D], names) -> (clean [T, K, D], warnings)
    prepare_episode(keypoints, names) -> (clean, warnings, still [K])
    load_predictor(model=NAME | checkpoint=PATH) -> Predictor
    Predictor.probabilities(list of [T, K, D]) -> list of [K, K]

Input rules (each broken one is an `InputError` with a one-line message): shape [T, K, D]
with D = 2 (image or plane x-y) or 3 (x-y-z of a 3-D tracker), K >= 2 and T >= MIN_FRAMES (a
packaged model may ask for more); finite values or NaN for missing ones; no keypoint missing in
every frame. Missing values are filled by linear interpolation over time (held at the ends),
with a warning that says how many. A keypoint that stands still (it moves no more than its own
frame-to-frame jitter, `structure_learning.models.rigidity.still_keypoints`; any units, T and
D) gets a warning, and a scene in which every keypoint does gets one that says there is too
little motion to tell anything. Positions are centred and scaled to unit RMS spread, so units,
offset and scale do not matter.

Models: `rigidity` and `rigidity_tree` (physics baselines, no training, any T and K, 2-D or
3-D) and packaged trained models (`structure_learning.inference.packaged`; those that read
positions only, such as `relational`, take 3-D keypoints as well; the feature models of the
thesis read x-y). A trained model sees sequences of the length it was trained on: longer inputs
are cut into overlapping windows whose probabilities are averaged, shorter ones are resampled
(linear interpolation) to that length.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from structure_learning.inference.readers import InputError
from structure_learning.pairs import pairs_within, valid_keypoints

#: fewest frames any model accepts (the distance statistics of `rigidity` need a few dozen
#: frames of motion to separate links from joints)
MIN_FRAMES = 20
#: at most this many windows of a long sequence are run through a trained model
MAX_WINDOWS = 8


def prepare_keypoints(
    keypoints, names: list[str] | None = None, min_frames: int = MIN_FRAMES
) -> tuple[np.ndarray, list[str]]:
    """Check and clean one episode. keypoints [T, K, D] -> (float64 [T', K, D], warnings),
    D = 2 or 3.

    T' = T less leading and trailing frames in which every keypoint is missing.
    """
    x, warnings, _ = prepare_episode(keypoints, names, min_frames)
    return x, warnings


def prepare_episode(
    keypoints, names: list[str] | None = None, min_frames: int = MIN_FRAMES
) -> tuple[np.ndarray, list[str], np.ndarray]:
    """`prepare_keypoints` and which keypoints stand still: (clean [T', K, D], warnings, bool
    [K]). A keypoint stands still when it moves no more than its own frame-to-frame jitter
    (`structure_learning.models.rigidity.still_keypoints`, measured on the frames where it was
    seen, before any gap is filled)."""
    try:
        x = np.array(keypoints, dtype=np.float64)
    except (TypeError, ValueError):
        raise InputError("keypoints are not a numeric array") from None
    if x.ndim != 3 or x.shape[-1] not in (2, 3):
        hint = ""
        if x.ndim == 4 and x.shape[-1] in (2, 3):
            hint = " (this looks like several episodes: pick one, e.g. with --episode I)"
        elif x.ndim == 3 and x.shape[1] in (2, 3):
            hint = f" (this looks like [T, {x.shape[1]}, K]: move the coordinate axis last)"
        raise InputError(
            f"keypoints must have shape [T, K, 2] or [T, K, 3] (frames, keypoints, x-y or "
            f"x-y-z); got {list(x.shape)}{hint}"
        )
    t, k, _ = x.shape
    names = [str(i) for i in range(k)] if names is None else list(names)
    if len(names) != k:
        raise InputError(f"{len(names)} names were given for {k} keypoints")
    if k < 2:
        raise InputError(f"need at least 2 keypoints to find links; got {k}")
    inf = np.isinf(x)
    if inf.any():
        bad = np.flatnonzero(inf.any(axis=(0, 2)))
        raise InputError(
            f"keypoints hold {int(inf.sum())} infinite values (keypoints "
            f"{_list_names(names, bad)}); mark missing values with NaN instead"
        )
    missing = np.isnan(x).any(axis=2)  # [T, K]
    x[missing] = np.nan
    never = np.flatnonzero(missing.all(axis=0))
    if never.size:
        raise InputError(
            f"keypoint {_list_names(names, never)} is missing (NaN) in every frame; "
            "drop it from the input"
        )
    present = ~missing.all(axis=1)
    first, last = np.flatnonzero(present)[[0, -1]]
    warnings = []
    if first > 0 or last < t - 1:
        warnings.append(
            f"dropped {first + t - 1 - last} leading/trailing frames in which every keypoint "
            "is missing"
        )
        x, missing = x[first : last + 1], missing[first : last + 1]
        t = x.shape[0]
    if t < min_frames:
        raise InputError(f"need at least {min_frames} frames; got {t}")
    from structure_learning.models.rigidity import still_keypoints

    still = still_keypoints(x)  # NaN where missing: the jitter of observed frames only
    if missing.any():
        warnings.append(_fill_missing(x, missing, names))
    warnings += _motion_warnings(still, names)
    return x, warnings, still


def _motion_warnings(still: np.ndarray, names: list[str]) -> list[str]:
    """The warnings for keypoints that stand still within their own jitter."""
    if still.all():
        return [
            "too little motion to tell anything: every keypoint stands still (it moves no more "
            "than its own frame-to-frame jitter), so no pair shows evidence for or against a "
            "link and no link is claimed"
        ]
    idx = np.flatnonzero(still)
    if idx.size == 1:
        return [
            f"keypoint {_list_names(names, idx)} stands still (it moves no more than its own "
            "frame-to-frame jitter): its links rest on the motion of the keypoints around it"
        ]
    if idx.size:
        return [
            f"keypoints {_list_names(names, idx)} stand still (they move no more than their own "
            "frame-to-frame jitter): no link between two of them is claimed, and their links to "
            "moving keypoints rest on those keypoints' motion"
        ]
    return []


def _list_names(names: list[str], idx: np.ndarray, most: int = 5) -> str:
    shown = ", ".join(f"'{names[i]}'" for i in idx[:most])
    return shown + (f" and {len(idx) - most} more" if len(idx) > most else "")


def _fill_missing(x: np.ndarray, missing: np.ndarray, names: list[str]) -> str:
    """Fill NaN in place by linear interpolation over time; returns the warning."""
    from structure_learning.data.transforms import interpolate_gaps

    interpolate_gaps(x, missing)
    cols = np.flatnonzero(missing.any(axis=0))
    per = ", ".join(f"'{names[i]}': {int(missing[:, i].sum())}" for i in cols[:5])
    more = f" and {len(cols) - 5} more keypoints" if len(cols) > 5 else ""
    return (
        f"interpolated {int(missing.sum())} missing keypoint positions in "
        f"{int(missing.any(axis=1).sum())} of {x.shape[0]} frames ({per}{more})"
    )


def normalise(x: np.ndarray) -> np.ndarray:
    """Centre on the mean position and scale to unit RMS spread: [T, K, D] -> [T, K, D]."""
    centred = x - x.mean(axis=(0, 1), keepdims=True)
    spread = np.sqrt(np.mean(centred**2) * x.shape[-1])
    return centred / spread if spread > 0 else centred


@dataclass
class Predictor:
    """A model ready to run. probabilities(episodes) takes clean [T, K, D] arrays."""

    name: str
    min_frames: int = MIN_FRAMES
    checkpoint: str | None = None
    sha256: str | None = None
    description: str = ""
    max_keypoints: int | None = None
    info: dict = field(default_factory=dict)

    def probabilities(self, episodes: list[np.ndarray]) -> list[np.ndarray]:
        raise NotImplementedError


@dataclass
class RigidityPredictor(Predictor):
    tree: bool = False
    cv_threshold: float | None = None

    def probabilities(self, episodes: list[np.ndarray]) -> list[np.ndarray]:
        from structure_learning.models import rigidity

        thr = self.cv_threshold or rigidity.DEFAULT_CV_THRESHOLD
        fn = rigidity.rigidity_tree_probs if self.tree else rigidity.rigidity_probs
        out: list[np.ndarray | None] = [None] * len(episodes)
        # episodes of one shape go through in one vectorised call
        for idx in _group_by_shape(episodes).values():
            batch = np.stack([normalise(episodes[i]) for i in idx])
            for i, p in zip(idx, fn(batch, thr)):
                out[i] = p
        return out


def _group_by_shape(episodes: list[np.ndarray]) -> dict[tuple, list[int]]:
    groups: dict[tuple, list[int]] = {}
    for i, e in enumerate(episodes):
        groups.setdefault(e.shape, []).append(i)
    return groups


@dataclass
class TrainedPredictor(Predictor):
    packaged: object = None
    network: object = None
    level: str = "object"
    inputs: tuple = ()
    n_frames: int | None = None
    batch_pairs: int = 2048
    batch_episodes: int = 32
    device: str = "cpu"

    def to(self, device: str) -> TrainedPredictor:
        """Run the network on `device` ("cpu", "cuda"); features stay numpy on the CPU."""
        self.network.to(device)
        self.device = device
        return self

    @property
    def geometry_only(self) -> bool:
        """The network reads raw positions only (no per-keypoint features of a fixed T)."""
        from structure_learning.models import POSITION_INPUTS

        return set(self.inputs) <= POSITION_INPUTS

    @property
    def keeps_units(self) -> bool:
        """The features are scaled by fixed ranges fitted on the training data
        (`scaling: dataset`), so positions must come in the units of that data."""
        from structure_learning.features import feature_config

        if self.geometry_only:
            return False
        return feature_config(self.packaged.feature_config).scaling == "dataset"

    def windows(self, x: np.ndarray) -> np.ndarray:
        """[T, K, D] -> [W, n_frames, K, D]: resampled up, or overlapping windows. A model that
        reads only positions takes a shorter clip as it is: interpolated frames would bend the
        distances of rigid links (a chord is shorter than its arc)."""
        n = self.n_frames
        t = x.shape[0]
        if n is None or t == n or (t < n and self.geometry_only):
            return x[None]
        if t < n:
            src = np.linspace(0, t - 1, n)
            lo = np.floor(src).astype(int)
            hi = np.minimum(lo + 1, t - 1)
            w = (src - lo)[:, None, None]
            return ((1 - w) * x[lo] + w * x[hi])[None]
        count = min(MAX_WINDOWS, int(np.ceil((t - n) / (n / 2))) + 1)
        starts = np.linspace(0, t - n, count).round().astype(int)
        return np.stack([x[s : s + n] for s in starts])

    def probabilities(self, episodes: list[np.ndarray]) -> list[np.ndarray]:
        from structure_learning.models import rigidity

        if self.max_keypoints is not None:
            for e in episodes:
                if e.shape[1] > self.max_keypoints:
                    raise InputError(
                        f"model {self.name} handles at most {self.max_keypoints} keypoints; "
                        f"the input has {e.shape[1]}"
                    )
        if not self.geometry_only and any(e.shape[-1] != 2 for e in episodes):
            raise InputError(
                f"model {self.name} reads x-y keypoints only; 3-D keypoints go to a model that "
                "reads positions (the default relational, or rigidity)"
            )
        # a model whose features were scaled by ranges fitted on its training data reads
        # positions in those units; any other is invariant to the units and reads them centred
        prepare = (lambda e: e) if self.keeps_units else normalise
        windows = [self.windows(prepare(e)) for e in episodes]
        out: list[np.ndarray | None] = [None] * len(episodes)
        # windows of one length (all of them, unless the model has no n_frames) form a batch
        by_length: dict[tuple[int, int], list[int]] = {}
        for n, w in enumerate(windows):  # (and of one dimension D)
            by_length.setdefault((w.shape[1], w.shape[-1]), []).append(n)
        for idx in by_length.values():
            rows = [r for n in idx for r in windows[n]]
            owner = np.repeat(idx, [len(windows[n]) for n in idx])
            probs = self._run_rows(rows)
            for n in idx:
                k = episodes[n].shape[1]
                p = probs[owner == n, :k, :k].mean(axis=0)
                p = 0.5 * (p + p.T)
                np.fill_diagonal(p, 0.0)
                if self.geometry_only:  # a distance a hinge sets is no link of its own
                    p = rigidity.hinge_chords(p, episodes[n])
                out[n] = p
        return out

    def _run_rows(self, rows: list[np.ndarray]) -> np.ndarray:
        """Rows [T, K_r, D] of one T and D, padded to a common K -> probabilities [R, K, K]."""
        import torch

        from structure_learning.features import episode_features

        k_max = max(r.shape[1] for r in rows)
        kp = np.full((len(rows), rows[0].shape[0], k_max, rows[0].shape[-1]), np.nan)
        n_kp = np.array([r.shape[1] for r in rows])
        for r, x in enumerate(rows):
            kp[r, :, : x.shape[1]] = x
        feats = {}
        if not self.geometry_only:
            feats = episode_features(kp, n_kp, self.packaged.feature_config)
            feats = {k: torch.from_numpy(v).to(self.device) for k, v in feats.items()}
        # raw positions [R, K, T, D] for models that read geometry (NaN in padding)
        feats["keypoints"] = torch.from_numpy(kp.swapaxes(1, 2).astype(np.float32)).to(self.device)
        valid = torch.from_numpy(valid_keypoints(n_kp, k_max)).to(self.device)
        with torch.inference_mode():
            if self.level == "object":
                return self._object_probs(feats, valid)
            return self._pair_probs(feats, valid, n_kp)

    def _object_probs(self, feats: dict, valid) -> np.ndarray:
        import torch

        chunks = []
        n = valid.shape[0]
        for s in range(0, n, self.batch_episodes):
            args = {name: feats[name][s : s + self.batch_episodes] for name in feats}
            args["mask"] = valid[s : s + self.batch_episodes]
            logits = self.network(*[args[name] for name in self.inputs])
            chunks.append(torch.sigmoid(logits).double().cpu().numpy())
        return np.concatenate(chunks)

    def _pair_probs(self, feats: dict, valid, n_kp: np.ndarray) -> np.ndarray:
        import torch

        rows, k_max = valid.shape
        iu, ju = np.triu_indices(k_max, 1)
        probs = np.zeros((rows, k_max, k_max))
        # rows go in chunks of about `batch_pairs` pairs; the context is sent once per chunk
        step = max(1, self.batch_pairs // max(1, len(iu)))
        for a in range(0, rows, step):
            b = min(rows, a + step)
            keep = pairs_within(n_kp[a:b], iu, ju)
            r_idx, p_idx = np.nonzero(keep)  # row in the chunk, pair index
            r = torch.from_numpy(r_idx).to(self.device)
            i = torch.from_numpy(iu[p_idx]).to(self.device)
            j = torch.from_numpy(ju[p_idx]).to(self.device)
            members = torch.stack([i, j], 1)  # [B, 2]
            chunk = {name: feats[name][a:b] for name in ("xy", "jerk", "psd")}
            args = {name: chunk[name][r[:, None], members] for name in chunk}  # [B, 2, L, 2]
            args.update(
                ctx_xy=chunk["xy"],
                ctx_jerk=chunk["jerk"],
                ctx_psd=chunk["psd"],
                ctx_valid=valid[a:b],
                ctx_index=r,
                i=i,
                j=j,
            )
            logits = self.network(*[args[name] for name in self.inputs])
            probs[a + r_idx, iu[p_idx], ju[p_idx]] = torch.sigmoid(logits).double().cpu().numpy()
        return probs + probs.transpose(0, 2, 1)


def predictor_from_packaged(packaged) -> TrainedPredictor:
    """A ready-to-run predictor from a `checkpoints.PackagedModel`."""
    from structure_learning.features import feature_config
    from structure_learning.inference.packaged import ModelFileError
    from structure_learning.models import (
        MODEL_INPUTS,
        MODEL_LEVEL,
        build_model,
        config_default,
        needs_context,
        reads_positions_only,
    )

    try:
        network = build_model(packaged.model, **packaged.model_kwargs)
        network.load_state_dict(packaged.state_dict)
        cfg = feature_config(packaged.feature_config)
    except (ValueError, RuntimeError, TypeError) as e:
        reason = str(e).strip().splitlines()[0]
        raise ModelFileError(
            f"{packaged.path}: its weights do not fit model '{packaged.model}': {reason[:160]}"
        ) from None
    network.eval()
    n_frames = packaged.input.get("n_frames")
    name = packaged.model
    min_frames = MIN_FRAMES if reads_positions_only(name) else max(MIN_FRAMES, cfg.nperseg)
    max_keypoints = None
    if needs_context(name):  # the context has a fixed number of keypoint slots
        max_keypoints = packaged.model_kwargs.get("k_max")
        if max_keypoints is None:
            max_keypoints = config_default(name, "k_max")
    return TrainedPredictor(
        name=Path(packaged.path).stem if packaged.path else packaged.model,
        min_frames=min_frames,
        checkpoint=packaged.path,
        sha256=packaged.sha256,
        description=f"trained {packaged.model}",
        max_keypoints=max_keypoints,
        info={
            "train_command": packaged.train_command,
            "metrics": packaged.metrics,
            "card": packaged.card,
        },
        packaged=packaged,
        network=network,
        level=MODEL_LEVEL[packaged.model],
        inputs=MODEL_INPUTS[packaged.model],
        n_frames=int(n_frames) if n_frames else None,
    )


#: what the models of `structure-learning models` are for: which are recommended and which are
#: references of the thesis (how each shipped file scores: docs/models.md, "Shipped models")
MODEL_ROLES = {
    "relational": "recommended: the default",
    "rigidity": "recommended: the physics baseline (no training; any T and K, 2-D or 3-D)",
    "rigidity_tree": "a variant of the physics baseline, for scenes of tree-shaped objects",
    "lstm_jerk": "thesis reference, not a recommendation: on clean 3-link pendulums it finds about "
    "half the links and never all three",
}
#: the role of a packaged file in the shipped folder that MODEL_ROLES does not name
UNKNOWN_ROLE = "packaged file, not one of the shipped recommendations"


def available_models() -> list[dict]:
    """The models `--model` accepts: physics baselines first, then shipped packaged files (in
    the order of MODEL_ROLES, then by name). Each row: name, kind ("physics" or "packaged"),
    role (MODEL_ROLES), description, path."""
    from structure_learning.inference.packaged import pretrained_files
    from structure_learning.models import PHYSICS_MODELS

    rows = [
        {"name": n, "kind": "physics", "role": MODEL_ROLES.get(n, ""), "description": d}
        for n, d in PHYSICS_MODELS.items()
    ]
    order = list(MODEL_ROLES)  # the recommended ones first, then the references, then others
    shipped = sorted(
        pretrained_files().items(),
        key=lambda item: (order.index(item[0]) if item[0] in order else len(order), item[0]),
    )
    for name, path in shipped:
        role = MODEL_ROLES.get(name, UNKNOWN_ROLE)
        rows.append(
            {"name": name, "kind": "packaged", "role": role, "description": str(path), "path": path}
        )
    return rows


def default_model() -> str:
    """`relational` when its packaged file is shipped (the most accurate model), else `rigidity`."""
    from structure_learning.inference.packaged import pretrained_files

    return "relational" if "relational" in pretrained_files() else "rigidity"


def load_predictor(model: str | None = None, checkpoint: str | None = None) -> Predictor:
    """The predictor for `--model NAME` or `--checkpoint PATH`.

    The default is the shipped `relational` model, or `rigidity` where it is not installed."""
    from structure_learning.inference import packaged as checkpoints

    if checkpoint is not None:
        return predictor_from_packaged(checkpoints.load_packaged(checkpoint))
    from structure_learning.models import PHYSICS_MODELS, is_physics

    shipped = checkpoints.pretrained_files()
    model = model or default_model()
    if is_physics(model):
        return RigidityPredictor(
            name=model, description=PHYSICS_MODELS[model], tree=model == "rigidity_tree"
        )
    if model in shipped:
        return predictor_from_packaged(checkpoints.load_packaged(shipped[model]))
    names = [m["name"] for m in available_models()]
    raise InputError(
        f"unknown model '{model}' (available: {', '.join(names)}); "
        "a trained model of your own goes in with --checkpoint FILE.pt"
    )
