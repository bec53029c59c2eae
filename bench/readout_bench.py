"""The homodyne readout (sum of <x_k> and of the trace) and its gradient, on the real and
imaginary planes (``hybridcv.fock.kets``) against the complex product it replaced, side by side
in one process:

    python bench/readout_bench.py

Prints, per ket shape, the relative difference of the values, the largest gradient difference
and the best of 3 x 300 jitted value-and-grad calls for each form (ms)."""

from __future__ import annotations

import time

import jax
import jax.numpy as jnp

from hybridcv.fock import kets


def complex_form(k: jax.Array) -> jax.Array:
    """The previous readout: ``2 Re <a_k>`` from the complex product, ``sum |psi|^2``."""
    qx = jnp.stack([kets.quad_x(k, m) for m in range(k.ndim - 1)], -1)
    return jnp.sum(qx) + jnp.sum(jnp.abs(k) ** 2)


def plane_form(k: jax.Array) -> jax.Array:
    return jnp.sum(kets.quad_x_all(k)) + jnp.sum(kets.trace(k))


def main() -> None:
    for shape in [(32, 11, 11), (32, 5, 5, 5, 5), (320, 11, 11)]:
        k = (jax.random.normal(jax.random.PRNGKey(0), shape)
             + 1j * jax.random.normal(jax.random.PRNGKey(1), shape)).astype(jnp.complex64)
        fo, fn = jax.jit(jax.value_and_grad(complex_form)), jax.jit(jax.value_and_grad(plane_form))
        (vo, go), (vn, gn) = fo(k), fn(k)
        times = {}
        for _ in range(3):
            for name, f in (("complex", fo), ("planes", fn)):
                t = time.perf_counter()
                for _ in range(300):
                    r = f(k)
                jax.block_until_ready(r)
                times.setdefault(name, []).append((time.perf_counter() - t) / 300 * 1e3)
        print(f"{shape}: value rel diff {float(abs(vo - vn) / abs(vo)):.1e}, grad max diff "
              f"{float(jnp.max(jnp.abs(go - gn))):.1e}; ms complex {min(times['complex']):.3f} "
              f"planes {min(times['planes']):.3f}")


if __name__ == "__main__":
    main()
