"""Calibrate the memory guard (hybridcv.fock.memory): the estimate its check uses against the
peak resident memory the workload adds, measured, over a grid of sizes.

Each grid point runs in a fresh subprocess. It imports JAX and hybridcv, reads its peak resident
memory (``resource.getrusage(RUSAGE_SELF).ru_maxrss``: the baseline, a process that has
imported hybridcv), runs the workload (``simulate``; training a hybrid ensemble; training a
classical ensemble; the a_max search; a noise curve), then reads the peak again. The estimate
is the one the guard itself computed for that workload: every ``check_memory`` the library
calls is wrapped to keep the largest estimate it was given, so the table measures the guard as
it runs, not a copy of its formulas. ``added = peak - baseline`` must be at most the estimate
(``margin = estimate / added``).

    python bench/memory_calibration.py                 # the grid, about 10 min on 2 cores
    python bench/memory_calibration.py --quick         # its first points
    python bench/memory_calibration.py -o bench/memory_calibration.json

The committed table (``bench/memory_calibration.json``) is read by tests/fock/test_memory.py,
which recomputes every estimate with today's code and fails if one falls below its measured
peak; docs/reliability.md shows it. Run single-threaded work as it runs in a study
(``HYBRIDCV_NATIVE_THREADS=1`` is not set here: the kernel's scratch is per thread and the
estimate counts every thread).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import resource
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

HERE = Path(__file__).resolve().parent

#: (workload, sizes): simulate (modes, cutoff, kernel, lossy); train (modes, layers, cutoff,
#: batch, seeds, kernel); classical (modes, layers, batch, seeds); amax (modes, layers, cutoff);
#: noise (modes, layers, cutoff; the first ``bits`` ENOB values of the default grid, ``draws``
#: draws each, on the 1000 samples)
GRID: list[dict[str, Any]] = [
    {"work": "simulate", "modes": 2, "cutoff": 10, "kernel": "native"},
    {"work": "simulate", "modes": 4, "cutoff": 11, "kernel": "native"},
    {"work": "simulate", "modes": 6, "cutoff": 8, "kernel": "native"},
    {"work": "simulate", "modes": 7, "cutoff": 8, "kernel": "xla"},
    {"work": "simulate", "modes": 8, "cutoff": 8, "kernel": "native"},
    {"work": "simulate", "modes": 3, "cutoff": 8, "kernel": "xla", "lossy": True},
    {"work": "simulate", "modes": 7, "cutoff": 12, "kernel": "native"},
    {"work": "train", "modes": 2, "layers": 1, "cutoff": 5, "batch": 32, "seeds": 1,
     "kernel": "native"},
    {"work": "train", "modes": 2, "layers": 2, "cutoff": 11, "batch": 32, "seeds": 10,
     "kernel": "native"},
    {"work": "train", "modes": 3, "layers": 2, "cutoff": 8, "batch": 32, "seeds": 4,
     "kernel": "native"},
    {"work": "train", "modes": 4, "layers": 1, "cutoff": 8, "batch": 32, "seeds": 2,
     "kernel": "native"},
    {"work": "train", "modes": 4, "layers": 1, "cutoff": 14, "batch": 32, "seeds": 1,
     "kernel": "native"},
    {"work": "train", "modes": 2, "layers": 1, "cutoff": 8, "batch": 32, "seeds": 2,
     "kernel": "xla"},
    {"work": "train", "modes": 3, "layers": 1, "cutoff": 6, "batch": 64, "seeds": 2,
     "kernel": "xla"},
    {"work": "classical", "modes": 4, "layers": 2, "batch": 32, "seeds": 10},
    {"work": "classical", "modes": 16, "layers": 3, "batch": 700, "seeds": 20},
    {"work": "amax", "modes": 3, "layers": 2, "cutoff": 8},
    {"work": "noise", "modes": 2, "layers": 1, "cutoff": 11, "bits": 8, "draws": 20},
]
QUICK = 4
#: the keys of a grid point (the rest of a row is measured)
GRID_KEYS = ("work", "modes", "layers", "cutoff", "batch", "seeds", "kernel", "lossy", "bits",
             "draws")


def _peak() -> int:
    """Peak resident memory of this process in bytes (Linux reports KiB)."""
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024


_SPIED: list[tuple[Any, Any]] = []
_MODULES = ("hybridcv.fock.memory", "hybridcv.fock.simulation", "hybridcv.circuits.execute",
            "hybridcv.models.amax", "hybridcv.noise.curves", "hybridcv.train.guard")


def _capture(stop: bool = False) -> list[int]:
    """Wrap every ``check_memory`` the library imported, keeping the estimates it is given
    (``stop``: raise :class:`_Estimated` at the first instead of checking it)."""
    import importlib

    import hybridcv.fock.memory as mem

    seen: list[int] = []
    real = mem.check_memory

    def spy(est: int, what: str) -> None:
        seen.append(int(est))
        if stop:
            raise _Estimated
        real(est, what)

    for name in _MODULES:  # sys.modules: a package's function may shadow its submodule's name
        importlib.import_module(name)
        mod = sys.modules[name]
        if hasattr(mod, "check_memory"):
            _SPIED.append((mod, mod.check_memory))
            mod.check_memory = spy
    return seen


def _restore_capture() -> None:
    while _SPIED:
        mod, real = _SPIED.pop()
        mod.check_memory = real


def _circuit(modes: int, lossy: bool) -> list[dict]:
    ops: list[dict] = []
    for m in range(modes):
        ops += [{"gate": "Sgate", "params": [0.1, 0.0], "modes": [m]},
                {"gate": "Dgate", "params": [0.2, 0.1], "modes": [m]},
                {"gate": "Kgate", "params": [0.05], "modes": [m]}]
    for m in range(modes - 1):
        ops.append({"gate": "BSgate", "params": [0.4, 0.1], "modes": [m, m + 1]})
    if lossy:
        ops += [{"gate": "LossChannel", "params": [0.9], "modes": [m]} for m in range(modes)]
    return ops


def _workload(p: dict[str, Any]) -> None:
    """Run the workload of grid point ``p`` (module docstring)."""
    import jax

    from hybridcv.models.spec import make_spec
    from hybridcv.train.config import TrainConfig
    from hybridcv.train.description import Run

    work = p["work"]
    if work == "simulate":
        from hybridcv.fock.simulation import simulate

        res = simulate(_circuit(p["modes"], p.get("lossy", False)), p["modes"], p["cutoff"],
                       kernel=p["kernel"])
        float(res.norm)
    elif work in ("train", "classical"):
        from hybridcv.train.driver import train_run
        from hybridcv.train.guard import check_training

        kind = "hybrid" if work == "train" else "classical"
        spec = make_spec(kind, modes=p["modes"], layers=p["layers"],
                         cutoff=p.get("cutoff", 5) if kind == "hybrid" else None,
                         a_max=0.2 if kind == "hybrid" else None)
        run = Run(spec, TrainConfig(epochs=2, batch_size=p["batch"]),
                  kernel=p.get("kernel"))
        check_training(run, p["seeds"])
        train_run(run, list(range(p["seeds"])))
    elif work == "amax":
        from hybridcv.models.amax import search_a_max

        search_a_max(make_spec("hybrid", modes=p["modes"], layers=p["layers"],
                               cutoff=p["cutoff"]))
    elif work == "noise":
        import numpy as np

        from hybridcv.data import load_dataset
        from hybridcv.models import init_params
        from hybridcv.noise.curves import bits_grid, draw_keys, noisy_accuracies

        spec = make_spec("hybrid", modes=p["modes"], layers=p["layers"], cutoff=p["cutoff"],
                         a_max=0.2)
        params = init_params(spec, jax.random.PRNGKey(0), 0.2)
        bits = np.asarray(bits_grid())[: p["bits"]]
        keys = draw_keys(jax.random.PRNGKey(1), bits.size, p["draws"])
        ds = load_dataset()
        noisy_accuracies(spec, params, keys, bits, ds.x_train, ds.y_train, ds.x_val, ds.y_val,
                         a_max=0.2)
    else:
        raise ValueError(f"unknown workload {work!r}")


class _Estimated(Exception):
    pass


def estimate(p: dict[str, Any]) -> int:
    """The bytes the guard estimates for grid point ``p``, with today's code and without
    running it: the workload is started and stopped at its first ``check_memory`` (every check
    runs before anything is allocated). tests/fock/test_memory.py calls this on every committed
    row."""
    seen = _capture(stop=True)
    old = os.environ.get("HYBRIDCV_MEMORY_LIMIT")
    os.environ["HYBRIDCV_MEMORY_LIMIT"] = "off"  # the guard's own verdict is not the question
    try:
        _workload(p)
    except _Estimated:
        return seen[0]
    finally:
        _restore_capture()
        if old is None:
            del os.environ["HYBRIDCV_MEMORY_LIMIT"]
        else:
            os.environ["HYBRIDCV_MEMORY_LIMIT"] = old
    raise RuntimeError(f"{p}: the workload never checked its memory")


def _point(p: dict[str, Any]) -> dict[str, Any]:
    """Run one grid point in this process; its row."""
    import jax.numpy as jnp

    import hybridcv  # noqa: F401

    jnp.zeros(1).block_until_ready()  # the CPU client: part of the baseline, as in a CLI run
    seen = _capture()
    base = _peak()
    t0 = time.perf_counter()
    _workload(p)
    seconds = time.perf_counter() - t0
    added = _peak() - base
    est = max(seen) if seen else None
    return {**p, "baseline_mib": round(base / 2**20, 1), "added_mib": round(added / 2**20, 1),
            "estimate_mib": None if est is None else round(est / 2**20, 1),
            "margin": None if est is None or added <= 0 else round(est / added, 2),
            "seconds": round(seconds, 1)}


def markdown(table: dict[str, Any]) -> str:
    """The calibration table as the Markdown docs/reliability.md shows (tested equal)."""
    lines = ["| workload | sizes | added (MiB) | estimate (MiB) | estimate / added |",
             "|---|---|---|---|---|"]
    for r in table["rows"]:
        sizes = ", ".join(f"{k} {r[k]}" for k in GRID_KEYS[1:] if k in r and k != "lossy")
        sizes += ", lossy" if r.get("lossy") else ""
        lines.append(f"| {r['work']} | {sizes} | {r['added_mib']} | {r['estimate_mib']} | "
                     f"{r['margin']} |")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true", help=f"only the first {QUICK} points")
    ap.add_argument("-o", "--output", help="write the table as JSON here")
    ap.add_argument("--point", help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.point:
        print(json.dumps(_point(json.loads(args.point))))
        return 0
    rows = []
    for p in GRID[:QUICK] if args.quick else GRID:
        out = subprocess.run([sys.executable, __file__, "--point", json.dumps(p)],
                             capture_output=True, text=True)
        if out.returncode != 0:
            print(f"{p}: failed\n{out.stderr[-2000:]}", file=sys.stderr)
            return 1
        row = json.loads(out.stdout.strip().splitlines()[-1])
        rows.append(row)
        print(f"{row['work']:9s} {json.dumps({k: v for k, v in p.items() if k != 'work'})}: "
              f"added {row['added_mib']} MiB, estimate {row['estimate_mib']} MiB, margin "
              f"{row['margin']}, {row['seconds']} s", flush=True)
    if args.output:
        import jax

        table = {"command": "python bench/memory_calibration.py -o " + args.output,
                 "date": time.strftime("%Y-%m-%d"), "machine": platform.machine(),
                 "cpus": os.cpu_count(), "jax": jax.__version__, "rows": rows}
        Path(args.output).write_text(json.dumps(table, indent=1) + "\n")
    bad = [r for r in rows if r["estimate_mib"] is None or r["margin"] is not None
           and r["margin"] < 1]
    print(f"{len(rows) - len(bad)} of {len(rows)} points: the estimate holds the peak")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
