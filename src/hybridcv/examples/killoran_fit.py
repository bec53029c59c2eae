"""Function fitting with a one-mode CV quantum neural network: the curve-fitting experiment of
Killoran, Bromley, Arrazola, Schuld, Quesada & Lloyd, "Continuous-variable quantum neural
networks", Phys. Rev. Research 1, 033063 (2019), arXiv:1806.06871,
rebuilt on :class:`hybridcv.circuits.Circuit`.

The model (one mode, ħ = 2, Fock cutoff ``D``)::

    f(x) = <psi(x)| x_hat |psi(x)>,   |psi(x)> = L_N ... L_1 D(x) |0>,
    L_i  = K(kappa_i) D(d_r_i e^{i d_phi_i}) R(theta2_i) S(s_r_i e^{i s_phi_i}) R(theta1_i)

The input ``x`` is a real displacement of the vacuum; a layer is the paper's CV-QNN layer
``Phi o D o U2 o S o U1`` (its Sec. III) where for one mode the interferometers ``U1``, ``U2`` are
rotations and the nonlinearity ``Phi`` is a Kerr gate. The expectation is not divided by the
trace (as in Strawberry Fields' Fock backend, which the authors used).

The cost (the authors' ``function_fitting.py``, XanaduAI/quantum-neural-networks@d28e68b,
lines 176-182)::

    C(theta) = (1/B) sum_b (f(x_b) - y_b)^2  +  lam * (|(1/B) sum_b Tr rho(x_b)| - 1)^2

the mean squared error over the ``B`` training points plus a penalty keeping the state inside
the truncated space (the trace averaged over the batch first, as in their code). docs/killoran.md
lists every setting with its source and the measured results.

Run ``python -m hybridcv.examples.killoran_fit --out DIR`` for the figure and the JSON of final
losses (all the paper's functions, its settings).
"""

from __future__ import annotations

import argparse
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np
import optax

from hybridcv.circuits import Circuit, Dgate, Kgate, Param, Rgate, Sgate
from hybridcv.io import atomic_output, write_json_atomic

#: the per-layer parameters, in the order their gates act (``L_i`` above)
LAYER_PARAMS = ("theta1", "s_r", "s_phi", "theta2", "d_r", "d_phi", "kappa")

#: the target functions of the authors' script (function_fitting.py@d28e68b lines 67-95, f1-f6)
TARGETS: dict[str, Callable[[jax.Array], jax.Array]] = {
    "sin(pi x)": lambda x: jnp.sin(jnp.pi * x),
    "x^3": lambda x: x ** 3,
    "|x|": jnp.abs,
    "sinc(pi x)": jnp.sinc,            # sin(pi x)/(pi x), 1 at x = 0
    "exp(x)": jnp.exp,
    "tanh(4x)": lambda x: jnp.tanh(4.0 * x),
}

#: the paper's settings (sources in docs/killoran.md)
PAPER = {"layers": 6, "cutoff": 10, "steps": 1000, "lr": 1e-3, "n_samples": 50,
         "noise": 0.1, "init_std": 0.05, "penalty": 0.0, "xmax": 1.0}


def qnn_circuit(layers: int, cutoff: int, dtype: Any = jnp.complex64,
                order: str = "paper") -> Circuit:
    """The one-mode network as a :class:`Circuit`: ``Dgate(Param("x"))`` (the input), then per
    layer ``i`` ``Rgate(L{i}.theta1)``, ``Sgate(L{i}.s_r, L{i}.s_phi)``, ``Rgate(L{i}.theta2)``,
    ``Dgate(L{i}.d_r, L{i}.d_phi)``, ``Kgate(L{i}.kappa)`` (Killoran et al.'s layer
    ``Phi o D o U2 o S o U1`` for one mode). ``order="script"`` puts each layer's ``Dgate``
    first, as the authors' function_fitting.py@d28e68b does (lines 138-146). Its free
    parameters: ``x`` and ``L{i}.<name>`` for ``name`` in :data:`LAYER_PARAMS`."""
    if order not in ("paper", "script"):
        raise ValueError(f"qnn_circuit: order is 'paper' or 'script', got {order!r}")
    prog = Circuit(1, cutoff, dtype=dtype, name=f"cvqnn_{layers}x{cutoff}")
    with prog.context as q:
        Dgate(Param("x")) | q[0]
        for i in range(layers):
            p = {n: Param(f"L{i}.{n}") for n in LAYER_PARAMS}
            if order == "script":
                Dgate(p["d_r"], p["d_phi"]) | q[0]
            Rgate(p["theta1"]) | q[0]
            Sgate(p["s_r"], p["s_phi"]) | q[0]
            Rgate(p["theta2"]) | q[0]
            if order == "paper":
                Dgate(p["d_r"], p["d_phi"]) | q[0]
            Kgate(p["kappa"]) | q[0]
    return prog


def init_params(key: jax.Array, layers: int, std: float = PAPER["init_std"],
                dtype: Any = jnp.float32) -> dict[str, dict[str, jax.Array]]:
    """Every layer parameter drawn from ``N(0, std^2)`` (the authors' ``sdev = 0.05`` for all
    seven, function_fitting.py@d28e68b lines 112-121): ``{"L{i}": {name: scalar}}``."""
    draws = std * jax.random.normal(key, (layers, len(LAYER_PARAMS)), dtype=dtype)
    return {f"L{i}": {n: draws[i, j] for j, n in enumerate(LAYER_PARAMS)}
            for i in range(layers)}


def predict(circuit: Circuit, params: Mapping[str, Any], x: jax.Array,
            kernel: str | None = None) -> tuple[jax.Array, jax.Array]:
    """``(<x_hat>, trace)`` per input, both ``(B,)``, for inputs ``x`` ``(B,)`` (per-sample
    ``Dgate(x)``; ħ = 2, not divided by the trace)."""
    res = circuit.run({"x": x, **params}, kernel=kernel)
    return res.quad_x(0), res.trace


def trace_penalty(trace: jax.Array, lam: float) -> jax.Array:
    """``lam * (|mean_b Tr rho_b| - 1)^2``: the authors' norm penalty (function_fitting.py
    @d28e68b lines 180-182, ``state_norm = |reduce_mean(trace)|``)."""
    return lam * (jnp.abs(jnp.mean(trace)) - 1.0) ** 2


def loss_fn(params: Mapping[str, Any], circuit: Circuit, x: jax.Array, y: jax.Array,
            penalty: float = 0.0, kernel: str | None = None) -> jax.Array:
    """``C = mean_b (f(x_b) - y_b)^2 + penalty * (|mean_b Tr rho_b| - 1)^2`` (module
    docstring)."""
    f, tr = predict(circuit, params, x, kernel)
    return jnp.mean((f - y) ** 2) + trace_penalty(tr, penalty)


def make_data(target: Callable[[jax.Array], jax.Array] | str, key: jax.Array,
              n: int = PAPER["n_samples"], noise: float = PAPER["noise"],
              xmax: float = PAPER["xmax"]) -> tuple[jax.Array, jax.Array]:
    """``(x, y)``: ``n`` inputs uniform in ``[-xmax, xmax]`` and ``y = f(x) + noise * N(0, 1)``
    from one seeded ``key`` (the paper: noisy samples in [-1, 1], noise std 0.1)."""
    f = TARGETS[target] if isinstance(target, str) else target
    kx, ky = jax.random.split(key)
    x = jax.random.uniform(kx, (n,), minval=-xmax, maxval=xmax)
    return x, f(x) + noise * jax.random.normal(ky, (n,))


@dataclass(frozen=True)
class Fit:
    """A finished fit: ``params`` (trained), ``losses`` ``(steps,)`` (the cost before each
    step), ``final_loss`` (the cost after the last step), ``mse`` (its MSE part),
    ``x``/``y`` (the training data), ``grid``/``curve``/``grid_trace`` (the fitted curve and
    its trace on a 200-point grid of [-xmax, xmax]), ``clean_mse`` (the curve against the
    noiseless target on the grid), ``seconds`` (wall time of the compiled training, compile
    included)."""

    params: dict
    losses: np.ndarray
    final_loss: float
    mse: float
    x: np.ndarray
    y: np.ndarray
    grid: np.ndarray
    curve: np.ndarray
    grid_trace: np.ndarray
    clean_mse: float
    seconds: float


def fit(target: Callable[[jax.Array], jax.Array] | str, *, layers: int = PAPER["layers"],
        cutoff: int = PAPER["cutoff"], steps: int = PAPER["steps"], lr: float = PAPER["lr"],
        seed: int = 0, n_samples: int = PAPER["n_samples"], noise: float = PAPER["noise"],
        init_std: float = PAPER["init_std"], penalty: float = PAPER["penalty"],
        xmax: float = PAPER["xmax"], order: str = "paper", kernel: str | None = None,
        dtype: Any = jnp.complex64) -> Fit:
    """Train the network of :func:`qnn_circuit` on noisy samples of ``target`` (a name in
    :data:`TARGETS` or a function) with optax Adam (``lr``, default betas and eps, as TF's
    ``AdamOptimizer()``) for ``steps`` full-batch steps in one jitted ``lax.scan``.

    ``seed`` gives the data key and the initialisation key (split from ``PRNGKey(seed)``);
    ``order``: the layer's gate order (:func:`qnn_circuit`). Defaults: the paper's settings
    (:data:`PAPER`)."""
    f = TARGETS[target] if isinstance(target, str) else target
    kdata, kinit = jax.random.split(jax.random.PRNGKey(seed))
    x, y = make_data(f, kdata, n_samples, noise, xmax)
    circuit = qnn_circuit(layers, cutoff, dtype, order)
    rdt = jnp.float64 if jnp.dtype(dtype) == jnp.complex128 else jnp.float32
    params0 = init_params(kinit, layers, init_std, rdt)
    opt = optax.adam(lr)

    def cost(p):
        return loss_fn(p, circuit, x, y, penalty, kernel)

    def step(carry, _):
        p, s = carry
        val, g = jax.value_and_grad(cost)(p)
        upd, s = opt.update(g, s, p)
        return (optax.apply_updates(p, upd), s), val

    grid = jnp.linspace(-xmax, xmax, 200)

    @jax.jit
    def train(p):
        (p, _), hist = jax.lax.scan(step, (p, opt.init(p)), None, length=steps)
        return p, hist, cost(p), predict(circuit, p, grid, kernel), predict(circuit, p, x, kernel)

    t0 = time.perf_counter()
    params, hist, final, (curve, gtr), (fx, _) = jax.block_until_ready(train(params0))
    seconds = time.perf_counter() - t0
    return Fit(params=jax.tree_util.tree_map(np.asarray, params), losses=np.asarray(hist),
               final_loss=float(final), mse=float(jnp.mean((fx - y) ** 2)),
               x=np.asarray(x), y=np.asarray(y), grid=np.asarray(grid),
               curve=np.asarray(curve), grid_trace=np.asarray(gtr),
               clean_mse=float(jnp.mean((curve - f(grid)) ** 2)), seconds=seconds)


def plot(fits: Mapping[str, Fit], path: Path | str) -> None:
    """The paper's curve-fitting figure: per function the training data (red dots), the target
    (green line) and the network's output (blue line)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    n = len(fits)
    cols = min(3, n)
    rows = -(-n // cols)
    fig, axes = plt.subplots(rows, cols, figsize=(3.2 * cols, 2.6 * rows), squeeze=False)
    for ax, (name, ft) in zip(axes.flat, fits.items(), strict=False):
        ax.plot(ft.grid, np.asarray(TARGETS[name](jnp.asarray(ft.grid))), color="#3f9b0b",
                lw=2, label="target")
        ax.scatter(ft.x, ft.y, color="#fb2943", s=12, zorder=2, label="data")
        ax.plot(ft.grid, ft.curve, color="#0165fc", lw=1.6, zorder=3, label="CV-QNN")
        ax.set_title(f"{name}  (MSE {ft.mse:.4f})", fontsize=9)
        ax.set_xticks([-1.0, -0.5, 0.0, 0.5, 1.0])
        ax.tick_params(labelsize=7)
    for ax in list(axes.flat)[n:]:
        ax.axis("off")
    axes.flat[0].legend(fontsize=7, loc="best")
    fig.tight_layout()
    with atomic_output(path) as tmp:
        fig.savefig(tmp, dpi=90, format=Path(path).suffix.lstrip(".") or "png")
    plt.close(fig)


def reproduce(out: Path | str, targets: tuple[str, ...] = tuple(TARGETS), seed: int = 0,
              **kw: Any) -> dict[str, Any]:
    """Fit every function in ``targets`` with the paper's settings (``kw`` overrides), write
    ``out/killoran_fit.png`` and ``out/killoran_fit.json`` (final losses, MSEs, traces,
    seconds, the settings) and return the JSON's dict."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    fits = {}
    for name in targets:
        fits[name] = fit(name, seed=seed, **kw)
        ft = fits[name]
        print(f"{name:12s} loss {ft.losses[0]:.4f} -> {ft.final_loss:.5f}  (clean MSE "
              f"{ft.clean_mse:.5f}, min trace {ft.grid_trace.min():.5f}, {ft.seconds:.1f} s)",
              flush=True)
    plot(fits, out / "killoran_fit.png")
    summary = {
        "settings": {**PAPER, **kw, "seed": seed},
        "functions": {n: {"initial_loss": float(f.losses[0]), "final_loss": f.final_loss,
                          "train_mse": f.mse, "clean_mse": f.clean_mse,
                          "min_trace_on_grid": float(f.grid_trace.min()),
                          "seconds": round(f.seconds, 2)} for n, f in fits.items()},
        "total_seconds": round(time.perf_counter() - t0, 1),
    }
    write_json_atomic(out / "killoran_fit.json", summary, indent=2)
    return summary


def main(argv: list[str] | None = None) -> None:
    """``python -m hybridcv.examples.killoran_fit --out DIR [--steps N] [--seed S]
    [--functions NAME ...] [--order paper|script]``."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", required=True, help="folder for killoran_fit.png and .json")
    ap.add_argument("--steps", type=int, default=PAPER["steps"])
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--functions", nargs="+", default=list(TARGETS), choices=list(TARGETS))
    ap.add_argument("--order", default="paper", choices=("paper", "script"),
                    help="the layer's gate order (paper: R S R D K; script: D R S R K)")
    a = ap.parse_args(argv)
    s = reproduce(a.out, tuple(a.functions), seed=a.seed, steps=a.steps, order=a.order)
    print(f"wrote {a.out}/killoran_fit.png and .json in {s['total_seconds']} s")


if __name__ == "__main__":
    main()
