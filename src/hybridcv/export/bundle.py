"""Export a trained hybrid run to a folder (Blackbird or PennyLane) and import it back.

An export folder holds:

* ``manifest.json``: format, spec, a_max, encoding order and scale, run id, seed, the file list,
  conventions (hbar = 2, readout), and — with a sample — its input, label and the network's
  ``<x>`` and probabilities for it (to check a foreign simulation against);
* ``classical.npz``: ``dense_in_kernel (8, 5M)``, ``dense_in_bias (5M,)``, ``dense_out_kernel
  (M, 4)``, ``dense_out_bias (4,)``;
* ``blackbird``: ``circuit.xbb`` (encoding as free parameters ``{enc<m>_<key>}``) and, with a
  sample, ``circuit_sample<i>.xbb`` (encoding filled in);
  ``pennylane``: ``cv_layers.npz`` (the 11 ``qml.CVNeuralNetLayers`` arrays, PennyLane names and
  shapes) and, with a sample, ``encoding_sample<i>.npz`` (``r, phi_r, a, phi_a, kappa``, (M,));
* ``README.txt``: how to run it in Strawberry Fields / PennyLane.

Arrays keep the spec's real dtype (float32 for complex64 nets), so :func:`load_exported` returns
bit-identical parameters and :func:`hybridcv.models.network.forward` reproduces the network's
predictions exactly (the Blackbird numbers are ``repr(float)``, exact for float32 and float64).
"""

from __future__ import annotations

import functools
import os
import re
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np

from hybridcv import __version__
from hybridcv.export.blackbird import cv_from_ops, parse_blackbird, to_blackbird
from hybridcv.export.pennylane import PENNYLANE_ORDER, pennylane_arrays, pennylane_shapes
from hybridcv.io import (
    atomic_output,
    ensure_writable_dir,
    read_json,
    write_json_atomic,
    write_text_atomic,
)
from hybridcv.models.hybrid import encode, encoding_scale
from hybridcv.models.network import forward
from hybridcv.models.spec import HybridSpec, spec_from_dict
from hybridcv.models.vocab import CV_NAMES, ENC_KEYS
from hybridcv.records import real_dtype_of, record_split, records_or_file, select_hybrid
from hybridcv.records import record_network as network_of_record

EXPORT_VERSION = 1
FORMATS = ("blackbird", "pennylane")
SPLITS = ("val", "train")
MANIFEST = "manifest.json"
CLASSICAL = "classical.npz"
CIRCUIT = "circuit.xbb"
CV_LAYERS = "cv_layers.npz"


# ---- records ---------------------------------------------------------------------------------
def select_record(source: str | os.PathLike, seed: int | None = None,
                  run_id: str | None = None, modes: int | None = None,
                  layers: int | None = None, cutoff: int | None = None) -> dict[str, Any]:
    """The one hybrid run record of a record file, a run or study folder, or a bundle that the
    selection picks (:func:`hybridcv.records.select_hybrid`; ``ValueError`` listing the
    matching runs otherwise)."""
    return select_hybrid(records_or_file(Path(source)), str(source), run_id=run_id, seed=seed,
                         modes=modes, layers=layers, cutoff=cutoff)


real_dtype = real_dtype_of


def record_network(record: Mapping[str, Any], which: str = "params"
                   ) -> tuple[HybridSpec, dict, float]:
    """``(spec, params, a_max)`` of a hybrid record (:func:`hybridcv.records.record_network`);
    ``ValueError`` for a classical record or one without an a_max."""
    spec, params, a_max = network_of_record(record, which)
    if not isinstance(spec, HybridSpec):
        raise ValueError("only hybrid networks can be exported")
    if a_max is None:
        raise ValueError(f"record {record.get('run_id', '?')} has no a_max")
    return spec, params, a_max


@functools.partial(jax.jit, static_argnums=(0, 3))
def _forward_jit(spec: HybridSpec, params: Any, x: jax.Array, a_max: float):
    """``(probs, xq, encoding)``: one compiled program per (spec, a_max, batch shape), shared
    by the exporter and :meth:`ExportedNetwork.forward`, so stored sample outputs are
    reproduced bit for bit."""
    out = forward(spec, params, x, a_max)
    return out.probs, out.xq, encode(spec, params, x, a_max)


# ---- export ----------------------------------------------------------------------------------
def _sample_outputs(spec, params, a_max, x: np.ndarray):
    xb = jnp.asarray(np.asarray(x)[None, :], real_dtype(spec))
    probs, xq, enc = _forward_jit(spec, params, xb, float(a_max))
    return np.asarray(enc)[0], np.asarray(xq)[0], np.asarray(probs)[0]


def _readme(spec: HybridSpec, fmt: str, sample_file: str | None) -> str:
    m, d = spec.modes, spec.cutoff
    lines = [f"hybridcv export ({fmt}): hybrid network with {m} mode(s), {spec.layers} CV "
             f"layer(s), Fock cutoff {d}, hbar = 2.", ""]
    if fmt == "blackbird":
        lines += [
            "Strawberry Fields:",
            "    import strawberryfields as sf",
            f"    prog = sf.load('{sample_file or CIRCUIT}')",
            f"    eng = sf.Engine('fock', backend_options={{'cutoff_dim': {d}}})",
            "    state = eng.run(prog" + ("" if sample_file else ", args={'enc0_r': ...}")
            + ").state",
            "    # (exported with --measure, the MeasureHomodyne lines sample x instead)",
            f"    xq = [state.quad_expectation(k)[0] for k in range({m})]",
        ]
    else:
        lines += [
            "PennyLane (pennylane-sf):",
            "    import numpy as np, pennylane as qml",
            f"    w = np.load('{CV_LAYERS}')",
            f"    dev = qml.device('strawberryfields.fock', wires={m}, cutoff_dim={d})",
            "    @qml.qnode(dev)",
            "    def circuit(r, phi_r, a, phi_a, kappa):     # encoding_sample<i>.npz",
            f"        for i in range({m}):",
        ]
        enc = {"S": "qml.Squeezing(r[i], phi_r[i], wires=i)",
               "D": "qml.Displacement(a[i], phi_a[i], wires=i)", "K": "qml.Kerr(kappa[i], wires=i)"}
        lines += [f"            {enc[g]}" for g in spec.encoding_order]
        lines += [f"        qml.CVNeuralNetLayers(*[w[n] for n in {list(PENNYLANE_ORDER)}],",
                  f"                              wires=range({m}))",
                  f"        return [qml.expval(qml.QuadX(i)) for i in range({m})]  "
                  "# qml.X in older PennyLane"]
    lines += ["", "Classical layers (classical.npz): y = x @ dense_in_kernel + dense_in_bias; "
              "encoding = sigmoid(y) * manifest['encoding']['scale'] read mode-major as "
              "(r, phi_r, a, phi_a, kappa) per mode; probs = softmax(xq @ dense_out_kernel + "
              "dense_out_bias).", "In hybridcv: hybridcv.export.load_exported(folder).", ""]
    return "\n".join(lines)


def _savez(path: Path, arrays: Mapping[str, np.ndarray]) -> None:
    """``np.savez`` of ``arrays`` to ``path``, atomically."""
    with atomic_output(path) as tmp:
        np.savez(tmp, **arrays)


def export_network(spec: HybridSpec, params: Mapping[str, Any], a_max: float, fmt: str,
                   out: str | os.PathLike, *, sample: Mapping[str, Any] | None = None,
                   measure: bool = False, meta: Mapping[str, Any] | None = None) -> list[Path]:
    """Write the export folder for one network; returns the files written.

    ``sample``: ``{"x": (n_in,) features, "index": i, "split": "val", "label": y}`` fills in
    the encoding for that input; ``meta`` (run id, seed, ...) goes into the manifest.
    """
    if fmt not in FORMATS:
        raise ValueError(f"format {fmt!r} not in {list(FORMATS)}")
    out = ensure_writable_dir(out)
    rdt = real_dtype(spec)
    cv = {n: np.asarray(params["cv"][n], rdt) for n in CV_NAMES}
    written: list[Path] = []
    classical = {f"{layer}_{k}": np.asarray(params[layer][k], rdt)
                 for layer in ("dense_in", "dense_out") for k in ("kernel", "bias")}
    _savez(out / CLASSICAL, classical)
    written.append(out / CLASSICAL)
    meta = dict(meta or {})
    files = {"classical": CLASSICAL}
    manifest: dict[str, Any] = {
        "format": fmt, "export_version": EXPORT_VERSION, "hybridcv_version": __version__,
        **meta, "spec": spec.to_dict(), "a_max": float(a_max), "param_dtype": rdt.name,
        "encoding": {"order": spec.encoding_order, "keys_per_mode": list(ENC_KEYS),
                     "scale": encoding_scale(spec, a_max).tolist(),
                     "legacy_block_scaling": spec.legacy_block_scaling},
        "conventions": {"hbar": 2.0, "readout": "<x_k> = Tr(x rho_k), x = a + a^dag, every mode, "
                        "not renormalised by the trace", "gates": "Strawberry Fields definitions"},
    }
    name = "hybridcv_" + "".join(c for c in str(meta.get("run_id", "network")) if c.isalnum())
    header = [f"run {meta.get('run_id')} seed {meta.get('seed')}"] if meta else []
    sample_file = None
    if fmt == "blackbird":
        text = to_blackbird(spec, cv, a_max, None, name=name, measure=measure, header=header)
        write_text_atomic(out / CIRCUIT, text)
        written.append(out / CIRCUIT)
        files["circuit"] = CIRCUIT
    else:
        arrays = pennylane_arrays(cv, spec.layers, spec.modes, rdt)
        _savez(out / CV_LAYERS, arrays)
        written.append(out / CV_LAYERS)
        files["cv_layers"] = CV_LAYERS
        manifest["pennylane"] = {
            "template": "qml.CVNeuralNetLayers", "argument_order": list(PENNYLANE_ORDER),
            "shapes": [list(s) for s in pennylane_shapes(spec.layers, spec.modes)],
            "device": f"strawberryfields.fock, cutoff_dim={spec.cutoff}, hbar=2"}
    if sample is not None:
        x = np.asarray(sample["x"])
        enc, xq, probs = _sample_outputs(spec, params, a_max, x)
        idx = sample.get("index", 0)
        if fmt == "blackbird":
            sample_file = f"circuit_sample{idx}.xbb"
            text = to_blackbird(spec, cv, a_max, enc, name=name, measure=measure,
                                header=header + [f"input sample {idx} ({sample.get('split')})"])
            write_text_atomic(out / sample_file, text)
        else:
            sample_file = f"encoding_sample{idx}.npz"
            _savez(out / sample_file, {k: enc[:, i] for i, k in enumerate(ENC_KEYS)})
        written.append(out / sample_file)
        files["sample"] = sample_file
        manifest["sample"] = {"index": idx, "split": sample.get("split"),
                              "label": sample.get("label"), "x": x.astype(float).tolist(),
                              "encoding": enc.astype(float).tolist(),
                              "xq": xq.astype(float).tolist(),
                              "probs": probs.astype(float).tolist()}
    write_text_atomic(out / "README.txt", _readme(spec, fmt, sample_file))
    written.append(out / "README.txt")
    manifest["files"] = files
    write_json_atomic(out / MANIFEST, manifest)
    written.append(out / MANIFEST)
    return written


def export_record(record: Mapping[str, Any], fmt: str, out: str | os.PathLike, *,
                  sample: int | None = None, split: str = "val", measure: bool = False,
                  which: str = "params") -> list[Path]:
    """Export a run record (``which``: final ``params`` or ``initial_params``). ``sample``
    indexes the paper's ``split`` (``val``: 300, ``train``: 700 samples)."""
    spec, params, a_max = record_network(record, which)
    smp = None
    if sample is not None:
        from hybridcv.data import load_dataset

        if split not in SPLITS:
            raise ValueError(f"split {split!r} not in {list(SPLITS)}")
        ds = load_dataset(record_split(record))  # the data the run was trained on
        xs, ys = (ds.x_val, ds.y_val) if split == "val" else (ds.x_train, ds.y_train)
        if isinstance(sample, bool) or not 0 <= sample < len(xs):
            raise ValueError(f"sample {sample!r} out of range; the {split} split has samples "
                             f"0..{len(xs) - 1}")
        smp = {"x": xs[sample], "index": int(sample), "split": split, "label": int(ys[sample])}
    meta = {"run_id": record.get("run_id"), "seed": record.get("seed"), "params": which,
            "data_split": record_split(record),
            **({"epoch": record["epoch"]} if "epoch" in record else {})}
    options = dict(record.get("options") or {})
    if options:  # the exported circuit is the ideal one; the run's options are recorded beside it
        meta["run_options"] = options
    return export_network(spec, params, a_max, fmt, out, sample=smp, measure=measure, meta=meta)


# ---- import ----------------------------------------------------------------------------------
@dataclass(frozen=True)
class ExportedNetwork:
    """An imported network: run it with ``hybridcv.models.network.forward(spec, params, x,
    a_max)``, :meth:`forward` or :meth:`predict`."""

    spec: HybridSpec
    params: dict
    a_max: float
    manifest: dict
    path: Path

    def predict(self, x) -> np.ndarray:
        """Softmax outputs ``(N, n_out)`` for ``x (N, n_in)`` (compiled once per shape)."""
        xb = jnp.asarray(np.asarray(x), real_dtype(self.spec))
        return np.asarray(_forward_jit(self.spec, self.params, xb, self.a_max)[0])

    def forward(self, x):
        """:func:`hybridcv.models.network.forward` of the network (``Forward``)."""
        return forward(self.spec, self.params, x, self.a_max)


#: what an export folder's files may be called: a plain file name, no folder, not hidden
_MEMBER_RE = re.compile(r"^[A-Za-z0-9_][A-Za-z0-9_.-]*$")


def _member(folder: Path, manifest: Mapping[str, Any], key: str) -> Path:
    """The file ``manifest["files"][key]`` of an export folder: a plain file name inside
    ``folder`` and a regular file, else ``ValueError`` naming the key (a manifest never makes
    the importer read a file outside its folder)."""
    files = manifest.get("files")
    name = files.get(key) if isinstance(files, Mapping) else None
    where = f"{str(folder / MANIFEST)!r}: files.{key}"
    if not (isinstance(name, str) and _MEMBER_RE.fullmatch(name)):
        raise ValueError(f"{where} must be the name of a file in the export folder, got "
                         f"{str(name)[:80]!r}")
    target = folder / name
    if target.resolve().parent != folder.resolve() or not target.is_file():
        raise ValueError(f"{where}: {name!r} is not a regular file of the export folder")
    return target


def load_exported(path: str | os.PathLike) -> ExportedNetwork:
    """Rebuild a network from an export folder (either format); ``ValueError``/
    ``FileNotFoundError`` naming what is wrong or missing."""
    path = Path(path)
    mpath = path / MANIFEST
    if not mpath.exists():
        raise FileNotFoundError(f"{str(path)!r} is not a hybridcv export (no {MANIFEST})")
    manifest = read_json(mpath)
    if not isinstance(manifest, dict):
        raise ValueError(f"{str(mpath)!r}: a manifest is a JSON object, got "
                         f"{type(manifest).__name__}")
    fmt = manifest.get("format")
    if fmt not in FORMATS or manifest.get("export_version") != EXPORT_VERSION:
        raise ValueError(f"{str(mpath)!r}: format {fmt!r} / export_version "
                         f"{manifest.get('export_version')!r} not readable (expected one of "
                         f"{list(FORMATS)}, version {EXPORT_VERSION})")
    for key in ("spec", "a_max", "files"):
        if key not in manifest:
            raise ValueError(f"{str(mpath)!r}: the manifest has no {key!r}")
    try:
        spec = spec_from_dict(manifest["spec"])
    except (TypeError, ValueError, KeyError, AttributeError) as exc:
        raise ValueError(f"{str(mpath)!r}: invalid spec: {exc}") from None
    if not isinstance(spec, HybridSpec):
        raise ValueError(f"{str(mpath)!r}: an export holds a hybrid network, got "
                         f"{spec.kind!r}")
    rdt = real_dtype(spec)
    with np.load(_member(path, manifest, "classical")) as z:
        params: dict[str, Any] = {
            layer: {k: np.asarray(z[f"{layer}_{k}"], rdt) for k in ("kernel", "bias")}
            for layer in ("dense_in", "dense_out")}
    if fmt == "pennylane":
        with np.load(_member(path, manifest, "cv_layers")) as z:
            missing = [n for n in PENNYLANE_ORDER if n not in z.files]
            if missing:
                raise ValueError(f"{manifest['files']['cv_layers']} lacks arrays {missing}")
            cv = pennylane_arrays({n: z[n] for n in PENNYLANE_ORDER}, spec.layers, spec.modes,
                                  rdt)
    else:
        prog = parse_blackbird(_member(path, manifest, "circuit").read_text())
        if prog.target_options.get("cutoff_dim") != spec.cutoff:
            raise ValueError(f"{CIRCUIT}: cutoff_dim {prog.target_options.get('cutoff_dim')} "
                             f"differs from the spec's cutoff {spec.cutoff}")
        cv, _ = cv_from_ops(spec, prog.ops, rdt)
    params["cv"] = cv
    return ExportedNetwork(spec, params, float(manifest["a_max"]), manifest, path)
