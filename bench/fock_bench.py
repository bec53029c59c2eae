"""Fock-kernel benchmark: jit compile time, steady forward+backward(+Adam) time per batch and
peak memory for the hybrid network's circuit, on both kernels (native C++ and XLA) side by side,
with piquasso 8 (the fastest peer) on network A.

    python bench/fock_bench.py                 # configs a, b, c on both kernels; peer on a
    python bench/fock_bench.py --no-peer       # hybridcv only
    python bench/fock_bench.py --config b --kernel native --steps 200

Configs (batch 32, complex64, <x> readout, Dense 8 -> 5M in, Dense M -> 4 out, Adam):
  a: 2 modes, cutoff 11, hybrid encoding + 1 CV layer   (the paper's network A)
  b: 4 modes, cutoff 5,  hybrid encoding + 3 CV layers  (the peers' config B)
  c: 4 modes, cutoff 11, hybrid encoding + 1 CV layer   (memory check: 11^4 amplitudes/sample)
Each (config, kernel) runs in a fresh subprocess so that its peak RSS is its own; the runs of one
invocation alternate kernels config by config, so the ratios compare like with like.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import time
from pathlib import Path

CONFIGS = {"a": (2, 1, 11), "b": (4, 3, 5), "c": (4, 1, 11)}
PEERS = Path(__file__).resolve().parents[1] / ".." / "shared" / "peers"


def child(config: str, steps: int, batch: int, kernel: str) -> dict:
    os.environ["HYBRIDCV_KERNEL"] = kernel
    import jax
    import jax.numpy as jnp
    import numpy as np
    import optax

    from hybridcv.models.network import forward, init_params
    from hybridcv.models.spec import HybridSpec
    from hybridcv.train.loop import cross_entropy

    m, layers, cutoff = CONFIGS[config]
    spec = HybridSpec(m, layers, cutoff, a_max=0.3)
    params = init_params(spec, jax.random.PRNGKey(0), 0.3)
    opt = optax.adam(1e-3, eps=1e-7)
    state = opt.init(params)
    rng = np.random.default_rng(0)
    x = jnp.asarray(rng.random((batch, 8)), jnp.float32)
    y = jnp.asarray(rng.integers(0, 4, batch))

    def loss(p, x, y):
        return jnp.mean(cross_entropy(forward(spec, p, x, 0.3).probs, y))

    @jax.jit
    def step(p, s, x, y):
        val, g = jax.value_and_grad(loss)(p, x, y)
        upd, s = opt.update(g, s, p)
        return optax.apply_updates(p, upd), s, val

    t0 = time.perf_counter()
    compiled = step.lower(params, state, x, y).compile()
    compile_s = time.perf_counter() - t0
    params, state, val = compiled(params, state, x, y)
    jax.block_until_ready(val)
    times = []
    for _ in range(steps):
        t = time.perf_counter()
        params, state, val = compiled(params, state, x, y)
        jax.block_until_ready(val)
        times.append(time.perf_counter() - t)
    fwd = jax.jit(lambda p, x: forward(spec, p, x, 0.3).probs)
    jax.block_until_ready(fwd(params, x))
    t = time.perf_counter()
    for _ in range(steps):
        out = fwd(params, x)
    jax.block_until_ready(out)
    fwd_s = (time.perf_counter() - t) / steps
    return {
        "config": config, "modes": m, "layers": layers, "cutoff": cutoff, "batch": batch,
        "compile_s": compile_s, "step_ms_median": 1e3 * float(np.median(times)),
        "step_ms_mean": 1e3 * float(np.mean(times)), "forward_ms": 1e3 * fwd_s,
        "peak_rss_mib": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
        "jax": jax.__version__, "device": str(jax.devices()[0]), "kernel": kernel,
    }


def run_peer(config: str) -> dict | None:
    script = PEERS / "run_piquasso.sh"
    if not script.exists():
        return None
    env = dict(os.environ, PEERS_RESULTS=str(Path("peer-results").resolve()),
               PEERS_QUIET_WAIT="60")
    proc = subprocess.run(["bash", str(script), config.upper()], capture_output=True, text=True,
                          env=env)
    files = sorted(Path("peer-results").glob(f"c_piquasso_jax_{config.upper()}_float32_same*"))
    if proc.returncode != 0 or not files:
        print(f"peer run failed (exit {proc.returncode}): {proc.stderr[-500:]}", file=sys.stderr)
        return None
    res = json.loads(files[-1].read_text())
    steady = res["steady_epoch_s"]
    return {"peer": "piquasso 8.0.2 + JAX (float32, per-total-photon cutoff 11)",
            "step_ms": 1e3 * steady / 22, "first_epoch_s": res["first_epoch_s"],
            "peak_rss_mib": res["peak_rss_mb"]}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--config", choices=sorted(CONFIGS), action="append")
    ap.add_argument("--kernel", choices=["native", "xla"], action="append",
                    help="kernels to run (default both)")
    ap.add_argument("--steps", type=int, default=100)
    ap.add_argument("--batch", type=int, default=32)
    ap.add_argument("--no-peer", action="store_true")
    ap.add_argument("--child", action="store_true", help=argparse.SUPPRESS)
    args = ap.parse_args()
    kernels = args.kernel or ["native", "xla"]
    if args.child:
        print(json.dumps(child(args.config[0], args.steps, args.batch, kernels[0])))
        return
    results = []
    for cfg in args.config or sorted(CONFIGS):
        steps = args.steps if cfg != "c" else max(5, args.steps // 10)
        for kernel in kernels:
            out = subprocess.run([sys.executable, __file__, "--child", "--config", cfg, "--steps",
                                  str(steps), "--batch", str(args.batch), "--kernel", kernel],
                                 capture_output=True, text=True, check=True)
            r = json.loads(out.stdout.strip().splitlines()[-1])
            results.append(r)
            print(f"hybridcv {cfg} [{kernel}]: M={r['modes']} L={r['layers']} D={r['cutoff']} "
                  f"batch {r['batch']}: compile {r['compile_s']:.2f} s, step (fwd+bwd+Adam) "
                  f"{r['step_ms_median']:.3f} ms median, forward {r['forward_ms']:.3f} ms, "
                  f"peak RSS {r['peak_rss_mib']:.0f} MiB", flush=True)
        by_kernel = {r["kernel"]: r for r in results if r["config"] == cfg}
        if len(by_kernel) == 2:
            ratio = by_kernel["xla"]["step_ms_median"] / by_kernel["native"]["step_ms_median"]
            print(f"ratio {cfg}: xla / native = {ratio:.2f}x per step", flush=True)
    if not args.no_peer and (args.config is None or "a" in args.config):
        peer = run_peer("a")
        if peer:
            for ours in (r for r in results if r["config"] == "a"):
                print(f"peer a: {peer['peer']}: step {peer['step_ms']:.3f} ms, first epoch "
                      f"(compile) {peer['first_epoch_s']:.1f} s; ratio peer/hybridcv "
                      f"[{ours['kernel']}] = {peer['step_ms'] / ours['step_ms_median']:.2f}x")
    Path("bench-results.json").write_text(json.dumps(results, indent=1))


if __name__ == "__main__":
    main()
