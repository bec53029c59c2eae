"""``hybridcv simulate``: run a circuit file from the vacuum and print its moments as JSON.

A thin wrapper around :func:`hybridcv.fock.simulate`. JAX is imported inside :func:`run`, never at
module import. For ``--dtype complex128`` this command (the CLI edge, never the library) turns on
``jax_enable_x64`` for the duration of the call (:func:`hybridcv.fock.conventions.x64_for`) and
restores the previous setting afterwards.
"""

from __future__ import annotations

import argparse
import json
import sys
from importlib import resources
from pathlib import Path
from typing import Any

from hybridcv.cli.common import add_output_arg, add_result_args, is_quiet
from hybridcv.io import read_input_text

NAME = "simulate"
EXAMPLE = "example"
DTYPES = ("complex64", "complex128")

DESCRIPTION = """\
Simulate a continuous-variable circuit in a truncated Fock basis, starting from the vacuum,
and print the result as JSON. Gates are the exact matrix elements <m|U|n> of the untruncated
operators (hbar = 2); the state is never renormalised."""

EPILOG = """\
circuit format (JSON):
  Either a list of ops, or an object {"n_modes": M, "cutoff": D, "ops": [...]} whose n_modes
  and cutoff are used when --modes / --cutoff are omitted (other keys such as "description"
  are ignored). An op is {"gate": NAME, "params": ..., "modes": [...]}:

    Dgate   [r, phi]      on [m]     displacement, alpha = r e^{i phi}
    Sgate   [r, phi]      on [m]     squeezing, z = r e^{i phi}
    Rgate   [phi]         on [m]     rotation exp(i phi n)
    Kgate   [kappa]       on [m]     Kerr exp(i kappa n^2)
    BSgate  [theta, phi]  on [j, k]  beamsplitter (the order of j, k matters)

  Blocks take a dict of lists over their M wires (K = M(M-1)/2), as PennyLane's templates:
    Interferometer    theta[K] phi[K] varphi[M]
    CVNeuralNetLayer  theta_1[K] phi_1[K] varphi_1[M] r[M] phi_r[M]
                      theta_2[K] phi_2[K] varphi_2[M] a[M] phi_a[M] k[M]
    HybridEncoding    a[M] phi_a[M] r[M] phi_r[M] kappa[M]   (per wire: D, then S, then K)

example:
  $ cat split.json
  [{"gate": "Dgate",  "params": [0.5, 0.0],    "modes": [0]},
   {"gate": "BSgate", "params": [0.7854, 0.0], "modes": [0, 1]}]
  $ hybridcv simulate split.json --modes 2 --cutoff 10
  $ hybridcv simulate example --ket     # the two-mode circuit shipped with hybridcv

output:
  JSON with "norm" (the trace of the truncated state: well below 1 means the cutoff is too
  small) and, per mode, "quad_x", "quad_p", "mean_photon", "quad_x_var", "quad_p_var",
  "photon_var" (not divided by norm). --ket adds "ket_shape" ([D] * M) and "ket_real",
  "ket_imag" flattened in C order, mode 0 most significant."""


def register(subparsers: Any) -> argparse.ArgumentParser:
    """Add the ``simulate`` subparser and set ``func=run``."""
    p = subparsers.add_parser(
        NAME,
        help="simulate a circuit from the vacuum and print its moments as JSON",
        description=DESCRIPTION,
        epilog=EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument(
        "circuit",
        metavar="CIRCUIT",
        help=f"circuit JSON file, '-' for stdin, or '{EXAMPLE}' for the circuit shipped with "
        f"hybridcv (write ./{EXAMPLE} for a file of that name)",
    )
    p.add_argument("--modes", "-m", type=int, metavar="M",
                   help="number of modes (default: the file's \"n_modes\")")
    p.add_argument("--cutoff", "-c", type=int, metavar="D",
                   help="per-mode Fock cutoff, levels 0..D-1 (default: the file's \"cutoff\")")
    p.add_argument("--dtype", choices=DTYPES, default=None,
                   help="complex dtype (default: the file's \"dtype\", else complex64); "
                   "complex128 enables jax_enable_x64 for this command")
    p.add_argument("--ket", action="store_true",
                   help="also print the final ket: ket_shape, ket_real, ket_imag")
    add_output_arg(p, "write the JSON to FILE instead of stdout (default: stdout)",
                   metavar="FILE")
    add_result_args(p, json_help="print the result as JSON (the default: this command's output "
                                 "is JSON; accepted for a uniform vocabulary)",
                    quiet_help="print nothing (with --output: only the file is written)")
    p.set_defaults(func=run)
    return p


def example_text() -> str:
    """The example circuit shipped as package data (``hybridcv/examples/circuit.json``)."""
    return (resources.files("hybridcv") / "examples" / "circuit.json").read_text(encoding="utf-8")


def read_circuit(source: str) -> tuple[Any, dict[str, Any]]:
    """Load ``(ops, defaults)`` from a file name, ``-`` (stdin) or ``example``.

    ``defaults`` holds the object's ``n_modes``, ``cutoff`` and ``dtype`` keys where present.
    """
    if source == EXAMPLE:
        name, text = f"<{EXAMPLE}>", example_text()
    elif source == "-":
        name, text = "<stdin>", sys.stdin.read()
    else:
        path = Path(source)
        if not path.exists() or path.is_dir():
            what = "is a directory" if path.is_dir() else "not found"
            raise FileNotFoundError(f"circuit file {source!r} {what}")
        name, text = source, read_input_text(path)
    try:
        data = json.loads(text)
    except json.JSONDecodeError as exc:
        raise ValueError(f"{name} is not valid JSON: {exc}") from exc
    if isinstance(data, list):
        return data, {}
    if isinstance(data, dict):
        if "ops" not in data:
            raise ValueError(f"{name}: a circuit object needs an \"ops\" list; "
                             f"got keys {sorted(data)}")
        defaults = {k: data[k] for k in ("n_modes", "cutoff", "dtype") if k in data}
        return data["ops"], defaults
    raise TypeError(f"{name}: expected a list of ops or an object with \"ops\", "
                    f"got {type(data).__name__}")


def _resolve(flag: Any, defaults: dict[str, Any], key: str, option: str) -> Any:
    if flag is not None:
        return flag
    if key in defaults:
        return defaults[key]
    raise ValueError(f"{option} is required: the circuit file gives no \"{key}\"")


def simulate_to_dict(ops: Any, n_modes: Any, cutoff: Any, dtype: Any, ket: bool) -> dict:
    """Run :func:`hybridcv.fock.simulate` and return the JSON-ready output of this command."""
    import numpy as np

    from hybridcv.fock import simulate
    from hybridcv.fock.conventions import x64_for

    with x64_for(dtype):
        res = simulate(ops, n_modes, cutoff, dtype=dtype)
    out: dict[str, Any] = {"n_modes": n_modes, "cutoff": cutoff, "dtype": str(dtype)}
    out.update(res.to_dict())
    if ket:
        if res.ket is not None:
            state, prefix = np.asarray(res.ket), "ket"
        else:  # a LossChannel made the state mixed: the interleaved density matrix
            state, prefix = np.asarray(res.dm), "dm"
        out[f"{prefix}_shape"] = list(state.shape)
        out[f"{prefix}_real"] = state.real.ravel().tolist()
        out[f"{prefix}_imag"] = state.imag.ravel().tolist()
    return out


def run(args: argparse.Namespace) -> int:
    """Execute ``hybridcv simulate``; returns the exit code."""
    ops, defaults = read_circuit(args.circuit)
    n_modes = _resolve(args.modes, defaults, "n_modes", "--modes")
    cutoff = _resolve(args.cutoff, defaults, "cutoff", "--cutoff")
    dtype = args.dtype if args.dtype is not None else defaults.get("dtype", DTYPES[0])
    if dtype not in DTYPES:
        raise ValueError(f"dtype {dtype!r} is not one of {list(DTYPES)}")
    out = simulate_to_dict(ops, n_modes, cutoff, dtype, ket=args.ket)
    from hybridcv.io import dumps_json, write_text_atomic

    text = dumps_json(out, indent=2, what="the simulate output")  # strict: never a bare NaN
    if args.output:
        write_text_atomic(args.output, text + "\n")
    elif not is_quiet(args):
        print(text)
    return 0
