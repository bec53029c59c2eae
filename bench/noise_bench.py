"""Benchmark: Fig. 4a + 4b (ENOB robustness) for network A and its classical counterpart B.

    python bench/noise_bench.py                 # train A and B briefly first (not timed)
    python bench/noise_bench.py STUDY_DIR       # or use the trained records of a folder

Times ``hybridcv noise DIR --per-gate`` in-process: the hybrid M=2, L=1, cutoff 11 (120
parameters) and the classical 8-10-2-4 net (124), 20 ENOB values x 10 draws, the groups ``all``
(both nets) and the four gate groups (hybrid), each network evaluated on the whole training and
validation sets (1000 samples), table + summary + PNG/SVG figures. The first ("cold") call
includes JIT compilation; the second ("warm") call in the same process reuses it. Wall and
process CPU time (all threads) are printed: on a shared machine the wall time depends on the
load, printed too. Training time is reported separately and not counted. Target: cold < 60 s
on the 2-core CPU.
"""

from __future__ import annotations

import argparse
import os
import platform
import sys
import tempfile
import time
from pathlib import Path

A_MAX_A = 0.4489  # paper-spec A9: the a_max of M=2, L=1, cutoff 11


def train_networks(folder: Path, epochs: int, seeds: list[int]) -> float:
    from hybridcv.models.spec import ClassicalSpec, HybridSpec
    from hybridcv.records import write_record
    from hybridcv.train import Run, TrainConfig, train_run

    t0 = time.perf_counter()
    for spec in (HybridSpec(2, 1, cutoff=11, a_max=A_MAX_A), ClassicalSpec(2, 1)):
        for rec in train_run(Run(spec, TrainConfig(epochs=epochs)), seeds):
            write_record(folder, rec)
    return time.perf_counter() - t0


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("folder", nargs="?", help="folder with trained records (default: train)")
    ap.add_argument("--epochs", type=int, default=20, help="brief training (default: 20)")
    ap.add_argument("--seeds", type=int, default=3, help="seeds per network (default: 3)")
    ap.add_argument("--out", help="output folder (default: a temporary folder)")
    args = ap.parse_args(argv)

    import jax

    from hybridcv.cli.app import main as hybridcv

    tmp = tempfile.TemporaryDirectory(prefix="noise_bench_")
    folder = Path(args.folder) if args.folder else Path(tmp.name) / "study"
    if args.folder is None:
        t_train = train_networks(folder, args.epochs, list(range(args.seeds)))
        print(f"# trained A and B, {args.epochs} epochs x {args.seeds} seeds: {t_train:.1f} s "
              "(not counted)", file=sys.stderr)
    out = Path(args.out) if args.out else Path(tmp.name) / "noise"
    cmd = ["noise", str(folder), "--per-gate", "-o", str(out), "-q"]
    times, cpu = [], []
    for _ in range(2):
        t0, c0 = time.perf_counter(), time.process_time()
        code = hybridcv(cmd)
        times.append(time.perf_counter() - t0)
        cpu.append(time.process_time() - c0)
        if code != 0:
            return code
    print()
    print("$ python bench/noise_bench.py"
          + (f" {args.folder}" if args.folder else f"   # trains {args.epochs} epochs first"))
    print("noise  Fig. 4a + 4b, network A (hybrid M2 L1 cutoff 11) + B (classical): "
          "20 ENOB x 10 draws x 5 groups, train+val sets")
    print(f"noise  cold (compile + curves + table + figures)  {times[0]:6.1f} s wall  "
          f"{cpu[0]:6.1f} s CPU   (target < 60 s wall)")
    print(f"noise  warm (same process, compiled)              {times[1]:6.1f} s wall  "
          f"{cpu[1]:6.1f} s CPU")
    print(f"noise  machine: {platform.machine()} {os.cpu_count()} CPU, jax {jax.__version__}, "
          f"{jax.devices()[0].platform}, load average {os.getloadavg()[0]:.1f} (other processes "
          "share the cores)")
    tmp.cleanup()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
