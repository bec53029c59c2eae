"""Training: compiled epochs, vmapped seed ensembles, run records."""

from hybridcv.train.loop import Data, EpochMetrics, TrainConfig, Trainer, train_ensemble
from hybridcv.train.run import paper_data, train_records, tree_from_lists, tree_to_lists

__all__ = ["Data", "EpochMetrics", "TrainConfig", "Trainer", "paper_data", "train_ensemble",
           "train_records", "tree_from_lists", "tree_to_lists"]
