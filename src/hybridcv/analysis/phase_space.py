"""What the quantum layer does to one input: the state after the encoding and after each gate
of the CV layers, as Wigner functions of every mode's reduced state (the gate progression that
the paper's supplement illustrates; docs/method.md §2.3).

For a trained (or initial) hybrid network and one input ``x``: the encoded product ket, then the
CV layers gate group by gate group (``U1, S, U2, D, K`` per layer, PennyLane's
``CVNeuralNetLayers`` order) or primitive gate by primitive gate, each applied exactly as in the
model (:func:`hybridcv.fock.circuit.cv_layer_ops`, the same truncated matrices). Every stage
keeps each mode's reduced density matrix, its Wigner function on a grid
(:func:`hybridcv.fock.wigner.wigner`), and ``<x>``, ``<p>`` both from the Fock-basis moments and
read off the Wigner function (``int x W dx dp``, not divided by the trace). The last stage's
``<x>`` is the homodyne readout the network's output layer sees.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import jax.numpy as jnp
import numpy as np

from hybridcv.fock import kets as fk
from hybridcv.fock.circuit import cv_layer_ops, product_ket, run_ops
from hybridcv.fock.wigner import wigner, wigner_moments
from hybridcv.models import hybrid as hyb
from hybridcv.models.spec import HybridSpec
from hybridcv.models.vocab import CV_NAMES

#: gate groups of one CV layer, in order, and the primitive gates each holds
GROUPS = (("U1", "interferometer 1"), ("S", "squeezing"), ("U2", "interferometer 2"),
          ("D", "displacement"), ("K", "Kerr"))


@dataclass
class Stage:
    """The state after one step: its label, the per-mode reduced dms ``(M, D, D)``, the trace and
    the per-mode Fock-basis ``<x>``, ``<p>``; Wigner functions once :func:`add_wigner` ran."""

    label: str
    rhos: np.ndarray
    trace: float
    quad_x: np.ndarray
    quad_p: np.ndarray
    wigner: np.ndarray | None = None
    wigner_x: np.ndarray | None = None
    wigner_p: np.ndarray | None = None
    wigner_norm: np.ndarray | None = None
    extra: dict[str, Any] = field(default_factory=dict)


def _stage(label: str, ket: jnp.ndarray, modes: int) -> Stage:
    return Stage(label=label,
                 rhos=np.stack([np.asarray(fk.ket_reduced_dm(ket, k)[0]) for k in range(modes)]),
                 trace=float(fk.trace(ket)[0]),
                 quad_x=np.asarray(fk.quad_x_all(ket)[0]),
                 quad_p=np.asarray(jnp.stack([fk.quad_p(ket, k)[0] for k in range(modes)])))


def _layer_groups(ops: list) -> list[tuple[str, list]]:
    """Split a layer's primitive ops into the five groups U1, S, U2, D, K."""
    out: list[tuple[str, list]] = []
    seen_s = False
    for op in ops:
        seen_s = seen_s or op.gate == "Sgate"
        name = {"Sgate": "S", "Dgate": "D", "Kgate": "K"}.get(op.gate, "U2" if seen_s else "U1")
        if out and out[-1][0] == name:
            out[-1][1].append(op)
        else:
            out.append((name, [op]))
    return out


def gate_progression(spec: HybridSpec, params: dict, a_max: float, x: np.ndarray,
                     every_gate: bool = False, kernel: str | None = None) -> list[Stage]:
    """The stages of one input ``x`` (``(n_in,)``): ``encoding``, then per layer ``l`` the gate
    groups ``L<l> U1 ... L<l> K`` (or, with ``every_gate``, every primitive gate, e.g.
    ``L1 BS(0,1)``). Pure-state simulation at ``spec.cutoff``, as in the model."""
    if spec.kind != "hybrid":
        raise ValueError(f"the gate progression needs a hybrid network, got {spec.kind}")
    xb = jnp.asarray(np.asarray(x, np.float32).reshape(1, -1))
    enc = hyb.encode(spec, params, xb, a_max)
    mode_kets = hyb.encoded_kets(spec, enc)
    ket = product_ket([mode_kets[:, w] for w in range(spec.modes)])
    stages = [_stage("encoding", ket, spec.modes)]
    wires = tuple(range(spec.modes))
    short = {"BSgate": "BS", "Rgate": "R", "Sgate": "S", "Dgate": "D", "Kgate": "K"}
    for layer in range(spec.layers):
        p = {n: params["cv"][n][layer] for n in CV_NAMES}
        ops = cv_layer_ops(p, wires)
        steps = ([(f"{short[o.gate]}({','.join(map(str, o.modes))})", [o]) for o in ops]
                 if every_gate else _layer_groups(ops))
        for name, group in steps:
            ket = run_ops(ket, group, spec.cutoff, spec.dtype, kernel=kernel)
            stages.append(_stage(f"L{layer + 1} {name}", ket, spec.modes))
    return stages


def add_wigner(stages: list[Stage], extent: float = 6.0, points: int = 121) -> np.ndarray:
    """Compute every stage's Wigner functions on the square grid ``[-extent, extent]^2``
    (``points`` per side) and their moments; returns the grid axis."""
    axis = np.linspace(-extent, extent, points)
    for st in stages:
        st.wigner = wigner(st.rhos, axis, axis)  # (M, P, P)
        mom = wigner_moments(st.wigner, axis, axis)
        st.wigner_norm, st.wigner_x, st.wigner_p = mom["norm"], mom["quad_x"], mom["quad_p"]
    return axis


def summary(stages: list[Stage]) -> list[dict[str, Any]]:
    """One row per (stage, mode): trace, ``<x>``/``<p>`` from the Fock moments and from the
    Wigner function, and the Wigner function's minimum (negative values: non-classical)."""
    rows = []
    for st in stages:
        for k in range(st.rhos.shape[0]):
            row = {"stage": st.label, "mode": k, "trace": st.trace,
                   "quad_x": float(st.quad_x[k]), "quad_p": float(st.quad_p[k])}
            if st.wigner is not None:
                row.update(wigner_x=float(st.wigner_x[k]), wigner_p=float(st.wigner_p[k]),
                           wigner_norm=float(st.wigner_norm[k]),
                           wigner_min=float(st.wigner[k].min()))
            rows.append(row)
    return rows
