"""The walk of one run from the command line to the kernel call (issue 24): the spec travels
inside one frozen :class:`~hybridcv.train.description.Run`, through at most 15 functions
("stops"), never back up a layer ("climbs"), and the kernel choice reaches the call of the gate
sequence as an argument, not through the environment.

The walk is measured, not listed by hand: ``hybridcv train`` (one tiny hybrid, one epoch) runs
under a profiler that records every function of hybridcv called with the run, or its spec, as an
argument (the spec's and the run's own methods excepted), in the order of first call; the
layers are those of tests/test_architecture.py.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

import pytest

from test_architecture import LAYERS

#: the largest number of functions the spec may pass through from the CLI to the kernel call
MAX_STOPS = 15


def _layer(module: str) -> int:
    for i, names in enumerate(LAYERS):
        if any(module == n or module.startswith(n + ".") for n in names):
            return i
    raise AssertionError(f"module {module} is in no layer")


def _walk(argv: list[str]) -> tuple[list, list, list]:
    """``(stops, calls)`` of a command: the hybridcv functions called with the run or its spec
    as an argument, in order of first call, up to the first call of the gate sequence
    (:func:`hybridcv.fock.circuit.apply_gates`); and every such call as ``(caller module,
    module, function)``."""
    from hybridcv.cli.app import main
    from hybridcv.models.spec import HybridSpec
    from hybridcv.train.description import Run

    stops: list[tuple[str, str]] = []
    calls: list[tuple[str, str, str]] = []
    kernels: list = []
    done = [False]
    mine = {"HybridSpec", "Run"}

    def carries(v) -> bool:
        return isinstance(v, HybridSpec | Run) or (isinstance(v, dict) and isinstance(
            v.get("run"), Run))

    def profile(frame, event, arg):
        if event != "call" or done[0]:
            return
        module = frame.f_globals.get("__name__", "")
        if not module.startswith("hybridcv"):
            return
        code = frame.f_code
        if code.co_name == "apply_gates" and module == "hybridcv.fock.circuit":
            done[0] = True  # the call of the gate sequence: the walk ends here
            kernels.append(frame.f_locals.get("kernel"))
            return
        names = code.co_varnames[:code.co_argcount + code.co_kwonlyargcount]
        args = [frame.f_locals.get(n) for n in names]
        if names and names[0] == "self" and type(args[0]).__name__ in mine:
            return  # the spec's and the run's own methods
        if not any(carries(a) for a in args):
            return
        caller = frame.f_back.f_globals.get("__name__", "") if frame.f_back else ""
        calls.append((caller, module, code.co_qualname))
        key = (module, code.co_qualname)
        if key not in stops:
            stops.append(key)

    sys.setprofile(profile)
    try:
        code = main(argv)
    finally:
        sys.setprofile(None)
    assert code == 0
    return stops, calls, kernels


@pytest.fixture(scope="module")
def walk(tmp_path_factory):
    out = tmp_path_factory.mktemp("walk") / "run"
    os.environ.pop("HYBRIDCV_KERNEL", None)
    stops, calls, kernels = _walk(["train", "--modes", "1", "--layers", "1", "--cutoff", "3",
                                   "--a-max", "0.2", "--seeds", "1", "--epochs", "1",
                                   "--no-figures", "-q", "--kernel", "xla", "-o", str(out)])
    return stops, calls, kernels, out


def test_the_spec_reaches_the_kernel_in_at_most_15_stops_and_never_climbs(walk):
    stops, calls, *_ = walk
    print("\n".join(f"{m}.{f}" for m, f in stops))
    assert len(stops) <= MAX_STOPS, stops
    climbs = [c for c in calls if c[0].startswith("hybridcv")
              and _layer(c[1]) > _layer(c[0])]
    assert not climbs, climbs


def test_the_kernel_choice_reaches_the_record_without_the_environment(walk):
    from hybridcv.records import load_records

    *_, kernels, out = walk
    assert kernels == ["xla"]  # the kernel reached the call of the gate sequence as an argument
    assert "HYBRIDCV_KERNEL" not in os.environ
    (rec,) = load_records(Path(out))
    assert rec["kernel"] == "xla" and rec["dtype"] == "complex64"
