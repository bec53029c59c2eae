"""Training: the run options, the pure loss and step, one epoch as a jit-compiled ``lax.scan``,
seed ensembles by ``vmap``, run records, and predictions of a stored run.

Modules: ``loss`` (:func:`cross_entropy`, :func:`objective`, :func:`training_loss`: the
objective of docs/method.md §4), ``step`` (:func:`make_step`: one jitted step with any optax
optimizer, for a loop of your own), ``options`` (:class:`RunOptions`, the beyond-the-paper
settings of a run), ``loop`` (:class:`TrainConfig`, :class:`Trainer`, :func:`train_ensemble`:
whole epochs compiled, seeds vmapped), ``run`` (the paper's data and :func:`train_records`),
``predict`` (a record's network on new inputs). docs/library.md shows them in use.
"""

from hybridcv.train.loop import (
    Data,
    EpochMetrics,
    TrainConfig,
    Trainer,
    TrainResult,
    make_optimizer,
    train_ensemble,
)
from hybridcv.train.loss import cross_entropy, objective, training_loss
from hybridcv.train.options import RunOptions
from hybridcv.train.predict import predict_probs
from hybridcv.train.run import paper_data, train_records
from hybridcv.train.step import make_step

__all__ = ["Data", "EpochMetrics", "RunOptions", "TrainConfig", "TrainResult", "Trainer",
           "cross_entropy", "make_optimizer", "make_step", "objective", "paper_data",
           "predict_probs", "train_ensemble", "train_records", "training_loss"]
