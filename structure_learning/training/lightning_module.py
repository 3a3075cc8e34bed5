"""The LightningModule: loss, optimiser, scheduler and metrics around a plain model.

One module serves both levels. Pair-level models give one logit per pair (batch["label"]);
object-level models give a K x K logit matrix whose loss covers only the upper triangle of
each episode's valid block. The network is built by name from `structure_learning.models`,
so a checkpoint is rebuilt from its `structure_learning` entry:

    ckpt = load_training_checkpoint(path)  # torch.load(weights_only=True), checked
    info = ckpt["structure_learning"]  # model, model_kwargs, level, features, k_max, threshold
    net = build_model(info["model"], **info["model_kwargs"])
    net.load_state_dict(net_state_dict(ckpt))

(`training.runs.load_net(path)` does both.) What the module adds to a checkpoint is plain Python and tensors
only, so `torch.load(weights_only=True)` reads it and no code from a checkpoint file ever runs.
"""

from __future__ import annotations

import math
import random

import lightning as L
import numpy as np
import torch
import torch.nn.functional as F
from torchmetrics import MetricCollection
from torchmetrics.classification import (
    BinaryAveragePrecision,
    BinaryF1Score,
    BinaryPrecision,
    BinaryRecall,
)

from structure_learning.metrics import selection_score
from structure_learning.models import MODEL_INPUTS, MODEL_LEVEL, build_model
from structure_learning.models import output_bias as output_bias_of
from structure_learning.pairs import ordered_pair_mask, unordered_pair_mask, valid_keypoints
from structure_learning.training.runs import checkpoint_block


def _metrics(prefix: str, threshold: float) -> MetricCollection:
    return MetricCollection(
        {
            "precision": BinaryPrecision(threshold=threshold),
            "recall": BinaryRecall(threshold=threshold),
            "f1": BinaryF1Score(threshold=threshold),
            "ap": BinaryAveragePrecision(thresholds=None),
        },
        prefix=prefix,
    )


class StructureModule(L.LightningModule):
    def __init__(
        self,
        model: str,
        model_kwargs: dict | None = None,
        lr: float = 1e-3,
        weight_decay: float = 1e-4,
        scheduler: str = "cosine",
        warmup_epochs: int = 0,
        pos_weight: float | str | None = None,
        threshold: float = 0.5,
        features: dict | None = None,
        k_max: int | None = None,
        output_bias: float | None = None,
    ):
        super().__init__()
        self.save_hyperparameters()
        self.level = MODEL_LEVEL[model]
        self.inputs = MODEL_INPUTS[model]
        self.net = build_model(model, **(model_kwargs or {}))
        if output_bias is not None:  # e.g. the log-odds of the training share of links
            with torch.no_grad():
                output_bias_of(self.net).fill_(float(output_bias))
        self.val_metrics = _metrics("val_", threshold)
        self.test_metrics = _metrics("test_", threshold)
        self.history: list[dict] = []
        self.test_outputs: list[dict[str, torch.Tensor]] = []
        # False while a test loop only collects predictions (the validation part's cut): its
        # metrics are not logged as test metrics
        self.log_test = True

    # -- forward and loss ------------------------------------------------------------------
    def forward(self, batch: dict[str, torch.Tensor]) -> torch.Tensor:
        return self.net(*(batch[k] for k in self.inputs))

    def _scores(self, batch):
        """(logits, targets) of the pairs the loss and metrics count, both [P]."""
        logits = self(batch)
        if self.level == "pair":
            return logits, batch["label"], logits
        m = unordered_pair_mask(batch["mask"])
        return logits[m], batch["adjacency"][m], logits

    def _loss(self, logits: torch.Tensor, target: torch.Tensor) -> torch.Tensor:
        pw = self.hparams.pos_weight
        pos_weight = None if pw is None else torch.tensor(float(pw), device=logits.device)
        return F.binary_cross_entropy_with_logits(logits, target, pos_weight=pos_weight)

    def training_step(self, batch, batch_idx):
        logits, target, _ = self._scores(batch)
        loss = self._loss(logits, target)
        self.log("train_loss", loss, on_step=True, on_epoch=True, batch_size=len(target))
        return loss

    def validation_step(self, batch, batch_idx):
        logits, target, _ = self._scores(batch)
        self.log("val_loss", self._loss(logits, target), on_epoch=True, batch_size=len(target))
        self.val_metrics.update(torch.sigmoid(logits), target.long())

    def on_validation_epoch_end(self):
        values = self.val_metrics.compute()
        self.val_metrics.reset()
        # checkpointing and early stopping watch this (metrics.selection_score)
        values["val_f1_ap"] = selection_score(values["val_f1"], values["val_ap"])
        self.log_dict(values)
        if not self.trainer.sanity_checking:
            row = {"epoch": int(self.current_epoch)}
            row.update({k: float(v) for k, v in values.items() if k != "val_f1_ap"})
            loss = self.trainer.callback_metrics.get("val_loss")
            row["val_loss"] = float(loss) if loss is not None else None
            self.history.append(row)

    def test_step(self, batch, batch_idx):
        logits, target, full = self._scores(batch)
        if self.log_test:
            self.log("test_loss", self._loss(logits, target), on_epoch=True, batch_size=len(target))
            self.test_metrics.update(torch.sigmoid(logits), target.long())
        keep = ("episode", "i", "j") if self.level == "pair" else ("episode",)
        out = {k: batch[k].detach().cpu() for k in keep}
        out["probs"] = torch.sigmoid(full).detach().float().cpu()
        self.test_outputs.append(out)

    def on_test_epoch_start(self):
        self.test_outputs = []

    def on_test_epoch_end(self):
        if self.log_test:
            self.log_dict(self.test_metrics.compute())
            self.test_metrics.reset()

    def test_probabilities(
        self, episodes: np.ndarray, k_max: int, n_keypoints: np.ndarray
    ) -> np.ndarray:
        """The collected test predictions as float32 [len(episodes), K, K] symmetric
        probabilities (zero outside each valid block and on the diagonal), rows in the order
        of `episodes`; n_keypoints [len(episodes)]."""
        row = {int(e): r for r, e in enumerate(episodes)}
        probs = np.zeros((len(episodes), k_max, k_max), np.float32)
        for out in self.test_outputs:
            rows = np.array([row[int(e)] for e in out["episode"]])
            p = out["probs"].numpy()
            if self.level == "pair":
                i, j = out["i"].numpy(), out["j"].numpy()
                probs[rows, i, j] = p
                probs[rows, j, i] = p
            else:
                k = p.shape[-1]
                probs[rows, :k, :k] = p
        valid = ordered_pair_mask(valid_keypoints(n_keypoints, k_max))
        return np.where(valid, probs, 0.0).astype(np.float32)

    # -- optimiser ---------------------------------------------------------------------------
    def configure_optimizers(self):
        opt = torch.optim.AdamW(
            self.parameters(), lr=self.hparams.lr, weight_decay=self.hparams.weight_decay
        )
        name = self.hparams.scheduler
        if name in (None, "none"):
            return opt
        if name == "cosine":
            epochs = max(int(self.trainer.max_epochs or 1), 1)
            warm = int(self.hparams.warmup_epochs)

            def factor(epoch: int) -> float:  # a Python float: the checkpoint keeps the lr
                if epoch < warm:
                    return (epoch + 1) / (warm + 1)
                progress = (epoch - warm) / max(epochs - warm, 1)
                return 0.5 * (1 + math.cos(math.pi * min(progress, 1.0))) * 0.99 + 0.01

            sched = torch.optim.lr_scheduler.LambdaLR(opt, factor)
            return {"optimizer": opt, "lr_scheduler": {"scheduler": sched, "interval": "epoch"}}
        if name == "plateau":
            sched = torch.optim.lr_scheduler.ReduceLROnPlateau(opt, mode="max", factor=0.5)
            return {
                "optimizer": opt,
                "lr_scheduler": {"scheduler": sched, "monitor": "val_f1_ap", "interval": "epoch"},
            }
        raise ValueError(f"unknown scheduler '{name}' (use cosine, plateau or none)")

    # -- checkpoints: enough to rebuild the net, and to resume bit for bit ------------------
    def on_save_checkpoint(self, checkpoint: dict) -> None:
        hp = self.hparams
        checkpoint["structure_learning"] = checkpoint_block(
            model=hp.model,
            model_kwargs=dict(hp.model_kwargs or {}),
            level=self.level,
            inputs=list(self.inputs),
            features=dict(hp.features or {}),
            k_max=hp.k_max,
            threshold=hp.threshold,
        )
        checkpoint["history"] = list(self.history)
        name, key, pos, has_gauss, gauss = np.random.get_state()
        checkpoint["rng"] = {  # a tensor, lists and numbers: no NumPy objects in the file
            "torch": torch.get_rng_state(),
            "numpy": [str(name), key.tolist(), int(pos), int(has_gauss), float(gauss)],
            "python": random.getstate(),
        }

    def on_load_checkpoint(self, checkpoint: dict) -> None:
        trainer = self._trainer
        if trainer is None or trainer.state.fn != "fit":
            return  # loading the best weights for testing keeps this run's history
        self.history = list(checkpoint.get("history", []))
        rng = checkpoint.get("rng")
        if rng is not None:
            torch.set_rng_state(rng["torch"])
            name, key, pos, has_gauss, gauss = rng["numpy"]
            np.random.set_state((name, np.asarray(key, np.uint32), pos, has_gauss, gauss))
            random.setstate(rng["python"])
