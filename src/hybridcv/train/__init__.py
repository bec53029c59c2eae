"""Training: the description of a run, the pure objective and step, one epoch as a jit-compiled
``lax.scan``, seed ensembles by ``vmap``, the one driver that turns a run into records, and
predictions of a stored run.

Modules: ``config`` (:class:`TrainConfig`: the training settings), ``description``
(:class:`Run`: network, physics, training, protocol and kernel as one frozen value),
``objective_fn`` (:func:`cross_entropy`, :func:`objective`, :func:`training_loss`: docs/method.md
§4), ``step`` (:func:`make_step`: one jitted step with any optax optimizer, for a loop of your
own), ``loop`` (:class:`Trainer`, :func:`train_ensemble`: whole epochs compiled, seeds
vmapped), ``driver`` (:func:`train_run`: a run over seeds -> records; the paper's data),
``predict`` (a record's network on new inputs), ``guard`` (the memory check before training).
docs/library.md shows them in use.
"""

from hybridcv.train.config import TrainConfig, make_optimizer
from hybridcv.train.description import Run
from hybridcv.train.driver import paper_data, run_of_record, train_run
from hybridcv.train.loop import Data, EpochMetrics, Trainer, TrainResult, train_ensemble
from hybridcv.train.objective_fn import cross_entropy, objective, training_loss
from hybridcv.train.predict import predict_probs
from hybridcv.train.step import make_step

__all__ = ["Data", "EpochMetrics", "Run", "TrainConfig", "TrainResult", "Trainer",
           "cross_entropy", "make_optimizer", "make_step", "objective", "paper_data",
           "predict_probs", "run_of_record", "train_ensemble", "train_run", "training_loss"]
