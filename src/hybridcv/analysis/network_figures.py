"""Fig. 2 of the paper from run records: accuracy curves (2e) and output activations (2a-d, the
inset of 2a included) of the exemplary run of each network.

One home for what ``hybridcv train`` / ``compare`` draw after training and what
``hybridcv report`` draws for networks A and B of a study (the same runs Fig. 3a marks).
"""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from hybridcv.analysis.networks import NETWORK_A, NETWORK_B, exemplary_run

__all__ = ["fig2", "networks_ab"]


def fig2(groups: Sequence[tuple[str, Sequence[dict]]], out: str | os.PathLike,
         epoch: int | None = None, untrained_epoch: int | None = None) -> list[Path]:
    """Accuracy curves and untrained / trained activation panels of each group's exemplary run
    (:func:`~hybridcv.analysis.networks.exemplary_run`), on the validation set of the run's own
    split. The panels show the network at the epochs its protocol names
    (:func:`hybridcv.records.figure_epochs`: the text's untrained network and epoch 195, or the
    code's checkpoints after 6 and 196 epochs) where the record holds them, else untrained and
    the last; ``epoch`` / ``untrained_epoch`` choose others (a checkpoint the record holds).
    The first panel (the first group, untrained: Fig. 2a) has the paper's inset."""
    from hybridcv.analysis.training_figures import accuracy_curves, activation_panels
    from hybridcv.data import load_dataset
    from hybridcv.records import figure_epochs, record_at_epoch, record_split
    from hybridcv.train.predict import predict_probs

    chosen = [(name, runs, dict(exemplary_run(runs))) for name, runs in groups]
    panels = []  # computed first: a bad epoch is refused before any file is written
    for row in range(2):
        for name, _, rec in chosen:
            first, last = figure_epochs(rec)
            ep = (first if untrained_epoch is None else untrained_epoch) if row == 0 else (
                last if epoch is None else epoch)
            tag = ("untrained" if ep == 0 else f"after {ep} epochs" if row == 0
                   else "trained" if ep == len(rec["metrics"]["val_acc"]) - 1
                   else f"epoch {ep}")
            ds = load_dataset(record_split(rec))
            probs = (predict_probs(rec, ds.x_val, "initial_params") if ep == 0 else
                     predict_probs(record_at_epoch(rec, ep), ds.x_val, "params"))
            panels.append((f"{name}, {tag} (seed {rec['seed']})", probs, ds.y_val))
    paths = accuracy_curves(chosen, Path(out) / "accuracy_curves")
    paths += activation_panels(panels, Path(out) / "activations", ncols=len(chosen))
    return paths


def _is(rec: Mapping[str, Any], net: Mapping[str, Any]) -> bool:
    s = rec.get("spec", {})
    return (s.get("kind") == net["kind"] and s.get("modes") == net["modes"]
            and s.get("layers") == net["layers"])


def networks_ab(records: Sequence[dict]) -> list[tuple[str, list[dict]]]:
    """The runs of networks A (at cutoff 11, or the largest cutoff present) and B among
    ``records`` that hold their initial and final parameters, as ``fig2`` groups (named with
    the cutoff); empty when either network is missing."""
    usable = [r for r in records if r.get("params") and r.get("initial_params")
              and r.get("max_val_acc") is not None]
    a = [r for r in usable if _is(r, NETWORK_A)]
    b = [r for r in usable if _is(r, NETWORK_B)]
    if not a or not b:
        return []
    cutoffs = sorted({int(r["spec"]["cutoff"]) for r in a})
    c = NETWORK_A["cutoff"] if NETWORK_A["cutoff"] in cutoffs else cutoffs[-1]
    a = [r for r in a if int(r["spec"]["cutoff"]) == c]
    return [(f"A hybrid (cutoff {c})", a), ("B classical", b)]
