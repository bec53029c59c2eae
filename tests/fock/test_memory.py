"""The size and memory guard (hybridcv.fock.memory): exact state sizes, the estimates' terms,
the limit from $HYBRIDCV_MEMORY_LIMIT, and refusals that name the numbers."""

from __future__ import annotations

import pytest

from hybridcv.fock.memory import (
    MAX_STATE_ELEMENTS,
    SizeError,
    check_memory,
    check_state_size,
    format_bytes,
    network_gates,
    simulate_bytes,
    state_elements,
    training_bytes,
)
from hybridcv.io import available_memory, parse_bytes


def test_state_sizes_are_exact_integers():
    assert state_elements(2, 11) == 121
    assert state_elements(4, 11, batch=32) == 32 * 14641
    assert state_elements(2, 5, mixed=True) == 5**4
    assert state_elements(30, 11) == 11**30  # no overflow


def test_estimates_count_states_and_gates():
    import math

    from hybridcv.fock import memory as mem

    # on the XLA path, by hand: the runtime, then 1.25 x (the states: 4 for simulate, 2M reduced
    # copies for the moments, 3 per gate of XLA's; one 10 x 10 gate; the programs per mode)
    def by_hand(size: int) -> int:
        states = mem.SIMULATE_STATES + 2 * 2 + mem.XLA_STATES_PER_GATE
        modelled = states * 100 * size + 100 * size + mem.COMPILE_BYTES_PER_MODE["xla"] * 2
        return mem.RUNTIME_BYTES + math.ceil(mem.SAFETY * modelled)

    assert simulate_bytes(2, 10, "complex64", n_single=1, kernel="xla") == by_hand(8)
    assert simulate_bytes(2, 10, "complex128", n_single=1, kernel="xla") == by_hand(16)
    # network A (M=2, L=1): encoding 6 + layer 10 one-mode gates, 2 beamsplitters
    assert network_gates(2, 1) == (16, 2)
    one = training_bytes(2, 1, 11, batch=32, ensemble=1)
    two = training_bytes(2, 1, 11, batch=32, ensemble=2)
    # the runtime and the compiled programs once, every state per seed of the ensemble
    assert abs(training_bytes(2, 1, 11, batch=32, ensemble=10) - one - 9 * (two - one)) <= 10
    assert two - one > (16 + 2 + 4) * 32 * 121 * 8  # at least the autodiff states of a seed


def test_the_limit_comes_from_the_environment(monkeypatch):
    monkeypatch.setenv("HYBRIDCV_MEMORY_LIMIT", "512M")
    assert available_memory() == (512 * 2**20, "$HYBRIDCV_MEMORY_LIMIT")
    check_memory(512 * 2**20, "fits")
    with pytest.raises(SizeError, match=r"^big needs about 1.0 GiB of memory, but 512.0 MiB is "
                                        r"available \(\$HYBRIDCV_MEMORY_LIMIT\)"):
        check_memory(2**30, "big")
    monkeypatch.setenv("HYBRIDCV_MEMORY_LIMIT", "off")
    assert available_memory()[0] is None
    check_memory(10**30, "anything")  # the guard is off
    monkeypatch.setenv("HYBRIDCV_MEMORY_LIMIT", "lots")
    with pytest.raises(ValueError, match="HYBRIDCV_MEMORY_LIMIT='lots'"):
        available_memory()
    monkeypatch.delenv("HYBRIDCV_MEMORY_LIMIT")
    n, where = available_memory()
    assert where == "MemAvailable in /proc/meminfo" and n > 0


def test_parse_bytes_and_format_bytes():
    assert parse_bytes("8G") == 8 * 2**30 and parse_bytes("1.5GiB") == 3 * 2**29
    assert parse_bytes("1000") == 1000 and parse_bytes("64k") == 65536
    assert format_bytes(1536) == "1.5 KiB" and format_bytes(100) == "100 B"


def test_a_state_no_machine_holds_is_refused_even_with_the_guard_off(monkeypatch):
    monkeypatch.setenv("HYBRIDCV_MEMORY_LIMIT", "off")
    check_state_size(12, 10)  # 10^12 amplitudes: below the bound
    assert MAX_STATE_ELEMENTS < 11**12
    with pytest.raises(SizeError, match=r"30 modes at cutoff 11 is a state of 11\^30"):
        check_state_size(30, 11, what="simulate")


def test_a_batch_counts_its_states_not_the_runtime_again():
    # one runtime and one set of programs; the states and gates once per sample
    one = simulate_bytes(1, 5, "complex64", n_single=7, kernel="xla")
    two = simulate_bytes(1, 5, "complex64", n_single=7, kernel="xla", batch=2)
    many = simulate_bytes(1, 5, "complex64", n_single=7, kernel="xla", batch=200)
    assert abs(many - one - 199 * (two - one)) <= 200
    assert many < 2 * one  # 200 samples of a 5-level mode are small beside the runtime


# ---- the calibration: every estimate is an upper bound of its measured peak ------------------
def _calibration():
    import importlib.util
    import json
    from pathlib import Path

    bench = Path(__file__).resolve().parents[2] / "bench" / "memory_calibration.py"
    spec = importlib.util.spec_from_file_location("memory_calibration", bench)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    table = json.loads((bench.parent / "memory_calibration.json").read_text())
    return mod, table


def test_every_estimate_holds_its_measured_peak():
    """bench/memory_calibration.json holds the peak resident memory each workload added,
    measured in a fresh process; today's guard must estimate at least that much for each (the
    estimate recomputed here, by the guard's own code, without running the workload)."""
    mod, table = _calibration()
    rows = table["rows"]
    assert {r["work"] for r in rows} == {"simulate", "train", "classical", "amax", "noise"}
    assert {r.get("kernel") for r in rows if r["work"] == "train"} == {"native", "xla"}
    for row in rows:
        point = {k: v for k, v in row.items() if k in mod.GRID_KEYS}
        est = mod.estimate(point)
        assert est >= row["added_mib"] * 2**20, (point, est / 2**20, row["added_mib"])


def test_the_calibration_table_in_the_docs_is_the_committed_one():
    from pathlib import Path

    mod, table = _calibration()
    page = (Path(__file__).resolve().parents[2] / "docs" / "reliability.md").read_text()
    begin, end = "<!-- memory calibration: begin -->\n", "<!-- memory calibration: end -->"
    assert page[page.index(begin) + len(begin):page.index(end)] == mod.markdown(table) + "\n"
