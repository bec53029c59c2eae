"""Tests for hybridcv.models.counting against the size tables of docs/method.md §2.8 and §3."""

from __future__ import annotations

import pytest

from hybridcv.models.counting import (
    classical_parameter_count,
    classical_widths,
    count_parameters,
    cv_layer_parameter_count,
    equivalent_classical_layer_size,
    hybrid_parameter_count,
)

# docs/method.md §2.8: hybrid sizes, rows M = 2..4, columns L = 1..5.
HYBRID_TABLE: dict[int, list[int]] = {
    2: [120, 138, 156, 174, 192],
    3: [184, 217, 250, 283, 316],
    4: [252, 304, 356, 408, 460],
}

# docs/method.md §3: classical sizes, rows M = 1..5, columns L = 1..5.
CLASSICAL_TABLE: dict[int, list[int]] = {
    1: [69, 75, 81, 87, 93],
    2: [124, 151, 171, 181, 193],
    3: [199, 235, 277, 293, 313],
    4: [259, 319, 381, 403, 433],
    5: [349, 423, 518, 548, 590],
}

HYBRID_CASES = [(m, i + 1, p) for m, row in HYBRID_TABLE.items() for i, p in enumerate(row)]
CLASSICAL_CASES = [(m, i + 1, p) for m, row in CLASSICAL_TABLE.items() for i, p in enumerate(row)]


def test_table_sizes() -> None:
    """Both tables are complete: 15 hybrid and 25 classical entries."""
    assert len(HYBRID_CASES) == 15
    assert len(CLASSICAL_CASES) == 25


@pytest.mark.parametrize(("modes", "layers", "expected"), HYBRID_CASES)
def test_hybrid_table(modes: int, layers: int, expected: int) -> None:
    """Every hybrid entry of §2.8."""
    assert hybrid_parameter_count(modes, layers) == expected
    assert count_parameters("hybrid", modes, layers) == expected


@pytest.mark.parametrize(("modes", "layers", "expected"), CLASSICAL_CASES)
def test_classical_table(modes: int, layers: int, expected: int) -> None:
    """Every classical entry of §3."""
    assert classical_parameter_count(modes, layers) == expected
    assert count_parameters("classical", modes, layers) == expected


@pytest.mark.parametrize(
    ("modes", "layers", "widths", "params"),
    [
        (1, 1, (8, 5, 2, 4), 69),
        (2, 1, (8, 10, 2, 4), 124),
        (3, 2, (8, 15, 3, 6, 4), 235),
        (5, 5, (8, 25, 4, 10, 6, 6, 9, 4), 590),
    ],
)
def test_named_widths(modes: int, layers: int, widths: tuple[int, ...], params: int) -> None:
    """The width lists named in §3."""
    assert classical_widths(modes, layers) == widths
    assert classical_parameter_count(modes, layers) == params


@pytest.mark.parametrize("modes", range(1, 6))
@pytest.mark.parametrize("layers", range(1, 6))
def test_classical_depth(modes: int, layers: int) -> None:
    """Input, the 5M input Dense, L hidden layers and the output: L + 3 widths."""
    widths = classical_widths(modes, layers)
    assert len(widths) == layers + 3
    assert widths[:2] == (8, 5 * modes) and widths[-1] == 4


def test_layer3_quirk() -> None:
    """A20: for L == 3 the last hidden width uses l2 as its input though no l2 layer exists."""
    m = 5
    h0 = equivalent_classical_layer_size(m, 5 * m, m)
    l1 = equivalent_classical_layer_size(m, h0, m)
    l2 = equivalent_classical_layer_size(m, l1, l1)
    assert classical_widths(m, 3) == (8, 25, h0, l1, equivalent_classical_layer_size(m, l2, m), 4)
    assert classical_widths(m, 3) == (8, 25, 4, 10, 9, 4)


def test_cv_layer_and_equivalent_size() -> None:
    """Per-layer count 2M(M-1) + 7M and the §3 matching formula, by hand."""
    assert [cv_layer_parameter_count(m) for m in range(1, 6)] == [7, 18, 33, 52, 75]
    # h0 for M=2: ceil((18 + 2*2) / (10 + 2 + 1)) = ceil(22/13) = 2.
    assert equivalent_classical_layer_size(2, 10, 2) == 2
    # M=5, n_in=n_out=10: ceil((75 + 50) / 21) = 6.
    assert equivalent_classical_layer_size(5, 10, 10) == 6
    # Exact division does not round up: M=5, n_in=4, n_out=5 -> 100/10 = 10.
    assert equivalent_classical_layer_size(5, 4, 5) == 10


def test_custom_io_sizes() -> None:
    """n_in and n_out enter the hybrid formula and the classical end widths."""
    assert hybrid_parameter_count(2, 1, n_in=3, n_out=2) == 5 * 2 * 4 + 18 + 2 * 3
    assert classical_widths(2, 1, n_in=3, n_out=2) == (3, 10, 2, 2)


def test_unknown_kind() -> None:
    """An unknown kind is a ValueError naming it."""
    with pytest.raises(ValueError, match="'quantum'"):
        count_parameters("quantum", 2, 1)
    with pytest.raises(ValueError, match="None"):
        count_parameters(None, 2, 1)  # type: ignore[arg-type]


@pytest.mark.parametrize("kind", ["hybrid", "classical"])
@pytest.mark.parametrize(
    ("modes", "layers", "bad"),
    [(0, 1, "modes"), (-1, 1, "modes"), (2, 0, "layers"), (2, -3, "layers")],
)
def test_non_positive_sizes(kind: str, modes: int, layers: int, bad: str) -> None:
    """modes < 1 or layers < 1 is a ValueError naming the argument and value."""
    value = modes if bad == "modes" else layers
    with pytest.raises(ValueError, match=rf"{bad} must be >= 1, got {value}"):
        count_parameters(kind, modes, layers)


@pytest.mark.parametrize("kind", ["hybrid", "classical"])
@pytest.mark.parametrize(("modes", "layers"), [(2.0, 1), (2, 1.0), ("2", 1), (True, 1)])
def test_non_int_sizes(kind: str, modes: object, layers: object) -> None:
    """Non-int modes or layers (bool included) is a TypeError."""
    with pytest.raises(TypeError, match="must be an int"):
        count_parameters(kind, modes, layers)  # type: ignore[arg-type]


def test_direct_function_errors() -> None:
    """The component functions validate their arguments too."""
    with pytest.raises(ValueError, match="modes"):
        cv_layer_parameter_count(0)
    with pytest.raises(ValueError, match="n_in"):
        equivalent_classical_layer_size(2, 0, 2)
    with pytest.raises(TypeError, match="n_out"):
        classical_widths(2, 1, n_out=4.0)  # type: ignore[arg-type]
