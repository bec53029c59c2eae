"""The a_max trace-threshold search (paper-spec §5, rebuilt from the authors' code).

a_max bounds the encoding amplitudes (``a_max * sigmoid``), initialises the CV-layer r and a,
and sets the ENOB amplitude range. The search, for an (M, L, cutoff) network:

1. initial guess: the first alpha on the grid 0, 0.01, 0.02, ... whose coherent state
   ``D(alpha)|0>`` keeps a trace <= threshold inside the cutoff (1.14 / 1.71 / 2.19 for cutoffs
   5 / 8 / 11);
2. decrement = guess / 200;
3. repeat until 100 consecutive passes: encode every mode with S(a, 0), D(a, 0), K(0) (raw values,
   no sigmoid), set every CV-layer r and a to a, draw every angle, phase and Kerr k uniformly on
   [0, 2pi); if the trace of the truncated state is below the threshold, a -= decrement and the
   pass counter resets, else the counter grows by one.

The loop is one compiled ``lax.while_loop``. Deterministic for a seed; :func:`find_a_max` caches
results on disk per (modes, layers, cutoff, seed, order, threshold).
"""

from __future__ import annotations

import functools
import json
import math
import os
import tempfile
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np

from hybridcv.fock import measure
from hybridcv.fock.validate import check_positive_int
from hybridcv.models.hybrid import CV_NAMES, cv_layers, cv_shapes, encoded_kets
from hybridcv.models.spec import HybridSpec

CONSECUTIVE_PASSES = 100
MAX_ITERATIONS = 200_000


def initial_guess(cutoff: int, threshold: float = 0.99, step: float = 0.01) -> float:
    """Smallest alpha on the grid ``k * step`` with ``sum_{n<cutoff} e^{-a^2} a^{2n}/n! <= thr``."""
    n = np.arange(cutoff)
    logfact = np.cumsum(np.log(np.maximum(n, 1)))
    k = 0
    while True:
        a = round(k * step, 10)
        if a == 0.0:
            tr = 1.0
        else:
            tr = float(np.sum(np.exp(-a * a + 2 * n * np.log(a) - logfact)))
        if tr <= threshold:
            return a
        k += 1


@functools.partial(jax.jit, static_argnames=("spec", "threshold"))
def _search(spec: HybridSpec, guess: jax.Array, key: jax.Array, threshold: float):
    m = spec.modes
    rdt = jnp.finfo(jnp.dtype(spec.dtype)).dtype
    dec = guess / 200.0
    shapes = cv_shapes(m, spec.layers)

    def trace_at(a, k):
        keys = jax.random.split(k, len(CV_NAMES))
        cv = {}
        for name, kk in zip(CV_NAMES, keys, strict=True):
            if name in ("r", "a"):
                cv[name] = jnp.full(shapes[name], a, rdt)
            else:
                cv[name] = jax.random.uniform(kk, shapes[name], rdt, 0.0, 2 * jnp.pi)
        zero = jnp.zeros((), rdt)
        enc = jnp.stack([a, zero, a, zero, zero]).astype(rdt)
        kets = encoded_kets(spec, jnp.broadcast_to(enc, (1, m, 5)))
        ket = kets[:, 0]
        for w in range(1, m):
            ket = ket[..., None] * kets[:, w].reshape((1,) + (1,) * (ket.ndim - 1) + (-1,))
        ket = cv_layers(spec, cv, ket)
        return measure.trace(ket)[0]

    def cond(c):
        a, count, _, it = c
        return (count < CONSECUTIVE_PASSES) & (a > 0) & (it < MAX_ITERATIONS)

    def body(c):
        a, count, k, it = c
        k, sub = jax.random.split(k)
        ok = trace_at(a, sub) >= threshold
        return (jnp.where(ok, a, a - dec), jnp.where(ok, count + 1, 0), k, it + 1)

    init = (guess.astype(rdt), jnp.asarray(0), key, jnp.asarray(0))
    a, count, _, it = jax.lax.while_loop(cond, body, init)
    return a, count, it


def search_a_max(spec: HybridSpec, seed: int = 0, threshold: float = 0.99) -> float:
    """Run the search for ``spec``'s (modes, layers, cutoff, encoding order); no caching."""
    if not (isinstance(threshold, float) and 0.0 < threshold < 1.0):
        raise ValueError(f"threshold must be a float in (0, 1), got {threshold!r}")
    guess = initial_guess(spec.cutoff, threshold)
    a, count, it = _search(spec, jnp.asarray(guess), jax.random.PRNGKey(seed), threshold)
    a = float(a)
    if a <= 0 or not math.isfinite(a):
        raise ValueError(f"a_max search failed for modes={spec.modes}, layers={spec.layers}, "
                         f"cutoff={spec.cutoff}: a_max reached {a}")
    if int(count) < CONSECUTIVE_PASSES:
        raise ValueError(f"a_max search did not converge in {int(it)} iterations")
    return a


def cache_dir() -> Path:
    """``$HYBRIDCV_CACHE_DIR`` or ``~/.cache/hybridcv``."""
    return Path(os.environ.get("HYBRIDCV_CACHE_DIR", Path.home() / ".cache" / "hybridcv"))


def _cache_key(spec: HybridSpec, seed: int, threshold: float) -> str:
    return (f"M{spec.modes}-L{spec.layers}-c{spec.cutoff}-seed{seed}-{spec.encoding_order}"
            f"-thr{threshold}-{spec.dtype}")


def find_a_max(modes: int, layers: int, cutoff: int, threshold: float = 0.99, seed: int = 0,
               encoding_order: str = "SDK", dtype: str = "complex64",
               cache: bool = True) -> float:
    """a_max for a hybrid network (paper-spec §5), cached on disk (JSON, one entry per key)."""
    check_positive_int("seed", seed, minimum=0)
    spec = HybridSpec(modes, layers, cutoff, encoding_order=encoding_order, dtype=dtype)
    key = _cache_key(spec, seed, threshold)
    path = cache_dir() / "amax.json"
    table: dict[str, float] = {}
    if cache and path.exists():
        try:
            table = json.loads(path.read_text())
        except (OSError, json.JSONDecodeError):
            table = {}
        if key in table:
            return float(table[key])
    a = search_a_max(spec, seed, threshold)
    if cache:
        table[key] = a
        try:
            path.parent.mkdir(parents=True, exist_ok=True)
            fd, tmp = tempfile.mkstemp(dir=path.parent, suffix=".tmp")
            with os.fdopen(fd, "w") as f:
                json.dump(table, f, indent=1, sort_keys=True)
            os.replace(tmp, path)
        except OSError:
            pass  # an unwritable cache only costs a recomputation
    return a


def resolve_a_max(spec: HybridSpec, seed: int = 0) -> float:
    """``spec.a_max`` if given, else the cached search result for the spec's size."""
    if spec.a_max is not None:
        return spec.a_max
    return find_a_max(spec.modes, spec.layers, spec.cutoff, seed=seed,
                      encoding_order=spec.encoding_order, dtype=spec.dtype)
