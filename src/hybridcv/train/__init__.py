"""Training: the run options, the pure loss and step, one epoch as a jit-compiled ``lax.scan``,
seed ensembles by ``vmap``, run records, and predictions of a stored run.

Modules: ``options`` (:class:`RunOptions`, the beyond-the-paper settings of a run), ``loop``
(:class:`TrainConfig`, :class:`Trainer`, :func:`train_ensemble`), ``run`` (the paper's data and
:func:`train_records`), ``predict`` (a record's network on new inputs).
"""

from hybridcv.train.loop import Data, EpochMetrics, TrainConfig, Trainer, train_ensemble
from hybridcv.train.options import RunOptions
from hybridcv.train.predict import predict_probs
from hybridcv.train.run import paper_data, train_records

__all__ = ["Data", "EpochMetrics", "RunOptions", "TrainConfig", "Trainer", "paper_data",
           "predict_probs", "train_ensemble", "train_records"]
