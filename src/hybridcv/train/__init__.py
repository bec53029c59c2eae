"""Training: compiled epochs, vmapped seed ensembles, run records, parameter-shift gradients."""

from hybridcv.train.loop import Data, EpochMetrics, TrainConfig, Trainer, train_ensemble
from hybridcv.train.param_shift import parameter_shift_forward, parameter_shift_grad
from hybridcv.train.run import paper_data, train_records, tree_from_lists, tree_to_lists

__all__ = [
    "Data", "EpochMetrics", "TrainConfig", "Trainer", "paper_data", "parameter_shift_forward",
    "parameter_shift_grad", "train_ensemble", "train_records", "tree_from_lists", "tree_to_lists",
]
