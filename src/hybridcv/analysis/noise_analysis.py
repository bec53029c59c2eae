"""The noise analysis of a folder of trained runs, end to end (docs/method.md §8, Fig. 4): what
``hybridcv noise`` runs, as two library functions.

* :func:`noise_analysis`: one trained network per kind (hybrid, classical), picked by
  :mod:`hybridcv.noise.select`, each evaluated over an ENOB grid x noise draws
  (:func:`hybridcv.noise.robustness_curve`); writes :data:`CURVES_CSV`, :data:`DRAWS_CSV`,
  :data:`SUMMARY_JSON` (the near-ideal bits of every curve) and Fig. 4a / 4b.
* :func:`distribution_analysis`: every well-trained network of a size under several noise
  seeds (:mod:`hybridcv.noise.distribution`); writes :data:`DISTRIBUTION_CSV`,
  :data:`DISTRIBUTION_JSON` and the violins of :data:`DISTRIBUTION_FIG`.

Both take the ENOB grid already checked (:func:`hybridcv.noise.bits_grid`), report progress
through ``on_curve(done, total, label)`` (once with ``done = 0``, then after every curve) and
notes through ``on_note(text)``, and return what they computed with the files they wrote.
JSON goes through :func:`hybridcv.io.write_json_atomic` (strict: an undefined number is ``null``).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

from hybridcv.io import write_csv_rows
from hybridcv.outcomes import NEAR_IDEAL_FRACTION, WELL_TRAINED_THRESHOLD

__all__ = ["CURVES_CSV", "DISTRIBUTION_CSV", "DISTRIBUTION_FIG", "DISTRIBUTION_JSON",
           "DRAWS_CSV", "SUMMARY_JSON", "default_output", "distribution_analysis",
           "noise_analysis"]

CURVES_CSV = "noise_curves.csv"
DRAWS_CSV = "noise_draws.csv"
SUMMARY_JSON = "noise_summary.json"
DISTRIBUTION_CSV = "enob_distribution.csv"
DISTRIBUTION_JSON = "enob_distribution.json"
DISTRIBUTION_FIG = "fig4c_enob_distribution"

Progress = Callable[[int, int, str], None]
Note = Callable[[str], None]


def _quiet(*_: Any) -> None:
    return None


def default_output(source: str | Path) -> Path:
    """Where the results go without an output folder: ``DIR/noise`` for a study or run folder,
    ``./NAME-noise`` for a records bundle ``NAME.jsonl.gz`` (a file holds no folder);
    ``hybridcv report`` looks there too."""
    from hybridcv.records import BUNDLE_SUFFIX, is_bundle

    src = Path(source)
    if is_bundle(src):
        return Path(src.name.removesuffix(BUNDLE_SUFFIX) + "-noise")
    return src / "noise"


def _trained(folder: str | Path, epoch: int | None, modes: int | None, layers: int | None,
             cutoff: int | None) -> dict[str, list[dict]]:
    from hybridcv.noise.select import trained_records
    from hybridcv.records import load_records, record_at_epoch

    records = [record_at_epoch(r, epoch) for r in load_records(folder)]
    return trained_records(records, modes, layers, cutoff)


def _data(records_by_kind: Mapping[str, list[dict]], folder: str | Path) -> Any:
    from hybridcv.records import records_split
    from hybridcv.train.driver import paper_data

    return paper_data(split=records_split([r for rs in records_by_kind.values() for r in rs],
                                          str(folder)))


def noise_analysis(folder: str | Path, out_dir: str | Path, bits: Any, *, group: str = "all",
                   per_gate: bool = False, select: str | None = None,
                   rank_by: str = "final_train_acc", modes: int | None = None,
                   layers: int | None = None, cutoff: int | None = None,
                   epoch: int | None = None, draws: int = 10, other_bits: float = 32.0,
                   seed: int = 0, common_noise: bool = True, bits_chunk: int | None = None,
                   figures: bool = True, on_curve: Progress = _quiet,
                   on_note: Note = _quiet) -> dict[str, Any]:
    """Robustness curves of one network per kind of ``folder`` (module docstring), written to
    ``out_dir``: ``{"entries": [...], "files": [...]}``, an entry per curve with its near-ideal
    bits. ``ValueError`` (before any work) when the folder holds nothing to evaluate."""
    import jax

    from hybridcv.io import ensure_writable_dir, json_safe, write_json_atomic
    from hybridcv.noise.select import curve_of, plan_curves, select_record

    by_kind = _trained(folder, epoch, modes, layers, cutoff)
    jobs, notes = plan_curves(by_kind, group, per_gate, select)
    if not jobs:
        raise ValueError(f"nothing to compute: {'; '.join(notes)}")
    out = ensure_writable_dir(out_dir)
    for n in notes:
        on_note(n)
    data = _data(by_kind, folder)
    key = jax.random.PRNGKey(seed)
    curves: dict[str, list] = {"4a": [], "4b": []}
    entries = []
    on_curve(0, len(jobs), "")
    for i, job in enumerate(jobs):
        rec = select_record(by_kind[job.kind], job.selection, rank_by)
        curve, entry = curve_of(job, rec, data, key, bits, draws, other_bits,
                                common_noise=common_noise, bits_chunk=bits_chunk or "auto",
                                rank_by=rank_by)
        curves[job.figure].append(curve)
        entries.append(entry)
        on_curve(i + 1, len(jobs), f"{job.kind}/{job.group}")
    all_curves = curves["4a"] + curves["4b"]
    write_csv_rows(out / CURVES_CSV, [row for c in all_curves for row in c.rows()])
    write_csv_rows(out / DRAWS_CSV, [
        {"figure": c.meta["figure"], "kind": c.kind, "group": c.group,
         "run_id": c.meta["run_id"], "bits": float(b), "draw": d,
         "val_acc": float(c.val_acc[i, d]), "train_acc": float(c.train_acc[i, d])}
        for c in all_curves for i, b in enumerate(c.bits) for d in range(c.draws)])
    summary = {
        "folder": str(folder),
        "settings": {"bits": [float(b) for b in bits], "draws": draws, "other_bits": other_bits,
                     "seed": seed, "common_noise": common_noise, "rank_by": rank_by,
                     "near_ideal_fraction": NEAR_IDEAL_FRACTION},
        "curves": entries,
    }
    write_json_atomic(out / SUMMARY_JSON, json_safe(summary), indent=2)
    written = [out / CURVES_CSV, out / DRAWS_CSV, out / SUMMARY_JSON]
    if figures:
        from hybridcv.analysis.noise_figures import plot_fig4a, plot_fig4b

        if curves["4a"]:
            written += plot_fig4a(curves["4a"], out)
        if curves["4b"]:
            written += plot_fig4b(curves["4b"], out)
    return {"entries": entries, "files": written}


def distribution_analysis(folder: str | Path, out_dir: str | Path, bits: Any, *,
                          per_gate: bool = False, modes: int | None = None,
                          layers: int | None = None, cutoff: int | None = None,
                          epoch: int | None = None, draws: int = 10, noise_seeds: int = 3,
                          other_bits: float = 32.0, common_noise: bool = True,
                          bits_chunk: int | None = None, figures: bool = True,
                          on_curve: Progress = _quiet, on_note: Note = _quiet
                          ) -> dict[str, Any]:
    """Near-ideal ENOB of every well-trained network of ``folder`` under noise seeds
    ``0..noise_seeds-1`` (module docstring), written to ``out_dir``:
    ``{"summary", "settings", "files"}``."""
    from hybridcv.analysis.enob_distribution import plot_distribution, summarize
    from hybridcv.io import ensure_writable_dir, json_safe, write_json_atomic
    from hybridcv.noise.distribution import (
        distribution_jobs,
        near_ideal_distribution,
        well_trained,
    )

    if noise_seeds < 1:
        raise ValueError(f"noise seeds must be >= 1, got {noise_seeds}")
    by_kind = _trained(folder, epoch, modes, layers, cutoff)
    good = {}
    for kind, recs in by_kind.items():
        w = well_trained(recs)
        if w:
            good[kind] = w
        on_note(f"{kind}: {len(w)} of {len(recs)} networks well trained (max validation "
                f"accuracy > {WELL_TRAINED_THRESHOLD})")
    if not good:
        raise ValueError(f"no well-trained network (max validation accuracy > "
                         f"{WELL_TRAINED_THRESHOLD}) to evaluate")
    jobs = distribution_jobs(good, per_gate=per_gate)
    out = ensure_writable_dir(out_dir)
    seeds = list(range(noise_seeds))
    total = len(jobs) * len(seeds)
    done = [0]

    def finished(row: Mapping[str, Any]) -> None:
        done[0] += 1
        on_curve(done[0], total, f"{row['kind']}/{row['group']} noise seed {row['noise_seed']}")

    on_curve(0, total, "")
    rows = near_ideal_distribution(jobs, _data(good, folder), bits, draws, seeds, other_bits,
                                   common_noise=common_noise, bits_chunk=bits_chunk or "auto",
                                   on_done=finished)
    summary = summarize(rows)
    write_csv_rows(out / DISTRIBUTION_CSV, rows)
    settings = {"bits": [float(b) for b in bits], "draws": draws, "noise_seeds": len(seeds),
                "other_bits": other_bits, "common_noise": common_noise,
                "near_ideal_fraction": NEAR_IDEAL_FRACTION,
                "well_trained_threshold": WELL_TRAINED_THRESHOLD}
    write_json_atomic(out / DISTRIBUTION_JSON,
                      json_safe({"folder": str(folder), "settings": settings,
                                 "summary": summary}))
    written = [out / DISTRIBUTION_CSV, out / DISTRIBUTION_JSON]
    if figures:
        written += plot_distribution(rows, out / DISTRIBUTION_FIG)["paths"]
    return {"summary": summary, "settings": settings, "files": written}
