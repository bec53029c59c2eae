"""Shared CLI pieces: network options, progress bars, and the x64 switch (edges only)."""

from __future__ import annotations

import argparse
import sys
from typing import Any


def add_network_args(p: argparse.ArgumentParser, kind: bool = True) -> None:
    """``--kind --modes --layers --cutoff --a-max --encoding-order`` and related options."""
    if kind:
        p.add_argument("--kind", default="hybrid", help="hybrid (default) or classical")
    p.add_argument("--modes", type=int, default=2, help="qumodes M (default 2)")
    p.add_argument("--layers", type=int, default=1, help="CV layers L (default 1)")
    p.add_argument("--cutoff", type=int, default=11,
                   help="per-mode Fock cutoff D >= 2 for hybrid nets (default 11)")
    p.add_argument("--a-max", type=float, default=None,
                   help="encoding amplitude bound; default: the cached trace-threshold search")
    p.add_argument("--encoding-order", default="SDK", choices=["SDK", "DSK"],
                   help="encoding gate order per mode (default SDK: Methods and code)")
    p.add_argument("--amplitude-init", default="uniform", choices=["uniform", "constant"],
                   help="CV amplitude init: uniform on [0, a_max] (paper) or constant a_max")
    p.add_argument("--classical-input", default="relu", choices=["relu", "linear"],
                   help="activation after the classical input layer (paper: relu)")
    p.add_argument("--dtype", default="complex64", choices=["complex64", "complex128"])


def add_train_args(p: argparse.ArgumentParser, epochs: int = 200, seeds: int = 10) -> None:
    p.add_argument("--seeds", type=int, default=seeds, help=f"number of seeds (default {seeds})")
    p.add_argument("--first-seed", type=int, default=0, help="seeds are first..first+N-1")
    p.add_argument("--epochs", type=int, default=epochs, help=f"epochs (default {epochs})")
    p.add_argument("--lr", type=float, default=1e-3, help="Adam learning rate (default 1e-3)")
    p.add_argument("--batch-size", type=int, default=32)
    p.add_argument("--l1", type=float, default=0.01,
                   help="L1 coefficient on CV-layer r and a (default 0.01)")
    p.add_argument("--gradient", default="autodiff", choices=["autodiff", "parameter_shift"],
                   help="quantum-layer gradient: autodiff (default) or parameter_shift (the "
                        "hardware-compatible shift rules; much slower in simulation)")


def spec_from_args(args: argparse.Namespace, kind: str | None = None):
    from hybridcv.models.spec import make_spec

    kind = kind or args.kind
    if kind == "hybrid":
        return make_spec("hybrid", modes=args.modes, layers=args.layers, cutoff=args.cutoff,
                         a_max=args.a_max, encoding_order=args.encoding_order,
                         amplitude_init=args.amplitude_init, dtype=args.dtype)
    if kind == "classical":
        return make_spec("classical", modes=args.modes, layers=args.layers,
                         input_activation=args.classical_input)
    raise ValueError(f"unknown kind {kind!r}; allowed: hybrid, classical")


def config_from_args(args: argparse.Namespace):
    from hybridcv.train.loop import TrainConfig

    return TrainConfig(epochs=args.epochs, batch_size=args.batch_size, learning_rate=args.lr,
                       l1=args.l1, gradient=getattr(args, "gradient", "autodiff"))


def seeds_from_args(args: argparse.Namespace) -> list[int]:
    if args.seeds < 1:
        raise ValueError(f"--seeds must be >= 1, got {args.seeds}")
    if args.first_seed < 0:
        raise ValueError(f"--first-seed must be >= 0, got {args.first_seed}")
    return list(range(args.first_seed, args.first_seed + args.seeds))


def enable_x64_if(dtype: str) -> None:
    """complex128 needs 64-bit JAX; the CLI (an edge) may switch it on, the library never does."""
    if dtype == "complex128":
        import jax

        jax.config.update("jax_enable_x64", True)


class EpochBar:
    """A tqdm progress bar over epochs showing mean loss and accuracy over the ensemble."""

    def __init__(self, total: int, desc: str, disable: bool = False):
        from tqdm import tqdm

        self.bar = tqdm(total=total, desc=desc, unit="epoch", file=sys.stderr, disable=disable,
                        dynamic_ncols=True)

    def __call__(self, epoch: int, m: Any) -> None:
        self.bar.update(1)
        self.bar.set_postfix(loss=f"{float(m.train_loss.mean()):.3f}",
                             acc=f"{float(m.train_acc.mean()):.3f}",
                             val=f"{float(m.val_acc.mean()):.3f}")

    def close(self) -> None:
        self.bar.close()


def add_beyond_args(p: argparse.ArgumentParser) -> None:
    """``--loss --detector-efficiency --shots --train-noise-bits`` (beyond the paper, issue 6)."""
    g = p.add_argument_group("beyond the paper: loss, shot noise, noise-aware training")
    g.add_argument("--loss", type=float, default=None, metavar="ETA",
                   help="photon-loss transmissivity in [0, 1] after each CV layer (hybrid only; "
                        "default: lossless)")
    g.add_argument("--detector-efficiency", type=float, default=None, metavar="ETA",
                   help="homodyne detection efficiency in [0, 1] (loss before detection; "
                        "hybrid only; default 1)")
    g.add_argument("--shots", type=int, default=None, metavar="N",
                   help="finite-shot homodyne readout: mean of N samples per mode "
                        "(straight-through gradient; hybrid only; default: exact <x>)")
    g.add_argument("--train-noise-bits", type=float, default=None, metavar="B",
                   help="noise-aware training: fresh Gaussian weight noise at B effective bits "
                        "(paper Eq. 2 ranges) on every step")


def beyond_from_args(args: argparse.Namespace, spec, a_max: float | None = None
                     ) -> tuple[dict, float | None]:
    """``(kwargs for train_records, resolved a_max)`` from :func:`add_beyond_args` flags: the
    ``forward_fn``/``param_noise`` hooks, ``options`` (non-default settings only, so they enter
    the record and its run id) and ``a_max`` (resolved for hybrid specs when a hook needs it).
    Empty when no flag is set. Loss/shot flags are ignored for classical specs (no photons)."""
    from hybridcv.models.lossy import trainer_kwargs
    from hybridcv.models.spec import HybridSpec

    loss = getattr(args, "loss", None)
    det = getattr(args, "detector_efficiency", None)
    shots = getattr(args, "shots", None)
    bits = getattr(args, "train_noise_bits", None)
    for flag, v in (("--loss", loss), ("--detector-efficiency", det)):
        if v is not None and not 0.0 <= v <= 1.0:  # also rejects NaN
            raise ValueError(f"{flag} must be a transmissivity in [0, 1], got {v}")
    if shots is not None and shots < 1:
        raise ValueError(f"--shots must be >= 1, got {shots}")
    if bits is not None and not bits > 0:
        raise ValueError(f"--train-noise-bits must be > 0 (effective bits), got {bits}")
    hybrid = isinstance(spec, HybridSpec)
    if not hybrid:
        loss = det = shots = None
    if loss is None and det is None and shots is None and bits is None:
        return {}, a_max
    if hybrid and a_max is None:
        from hybridcv.models.amax import resolve_a_max

        a_max = resolve_a_max(spec)
    kw, options = trainer_kwargs(spec, a_max, 1.0 if loss is None else loss,
                                 1.0 if det is None else det, shots, bits)
    if options:
        kw["options"] = options
    if hybrid:
        kw["a_max"] = a_max
    return kw, a_max
