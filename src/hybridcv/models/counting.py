"""Parameter counts of the hybrid CV network and of its size-matched classical network.

Hybrid model (docs/method.md §2.8): an input ``Dense(5M)`` encoding layer, ``L`` CV layers of
``2M(M-1) + 7M`` parameters each (the paper's printed ``M(M-1)`` is a typo, A1), and an output
``Dense(n_out)`` on the ``M`` quadrature expectations::

    P_hybrid = 5M(n_in + 1) + L * (2M(M-1) + 7M) + n_out * (M + 1)

Classical model (docs/method.md §3, A20): the layer widths produced by the authors'
layer-matching code (``utilities.get_equivalent_classical_layer_size`` and
``quantum_base_kerr.Net``), quirk included.
"""

from __future__ import annotations

from collections.abc import Callable

from hybridcv.fock.validate import check_positive_int as _check_positive_int

__all__ = [
    "classical_parameter_count",
    "classical_widths",
    "count_parameters",
    "cv_layer_parameter_count",
    "equivalent_classical_layer_size",
    "hybrid_layer_counts",
    "hybrid_parameter_count",
]


def _ceil_div(a: int, b: int) -> int:
    """Exact integer ``ceil(a / b)`` for ``b > 0``."""
    return -(-a // b)


def cv_layer_parameter_count(modes: int) -> int:
    """Number of parameters in one CV layer: ``2M(M-1) + 7M`` (docs/method.md §2.3, §2.8).

    Two interferometers with ``M(M-1)/2`` beamsplitters (θ, φ each) and ``M`` rotations each, plus
    ``M`` squeezers (r, φ), ``M`` displacements (a, φ) and ``M`` Kerr gates.

    Raises:
        TypeError: If ``modes`` is not an int.
        ValueError: If ``modes < 1``.
    """
    m = _check_positive_int("modes", modes)
    return 2 * m * (m - 1) + 7 * m


def hybrid_parameter_count(modes: int, layers: int, n_in: int = 8, n_out: int = 4) -> int:
    """Total parameters of the hybrid network (docs/method.md §2.8).

    ``5M(n_in + 1) + L * (2M(M-1) + 7M) + n_out * (M + 1)``; e.g. 120 for ``M=2, L=1``.

    Raises:
        TypeError: If an argument is not an int.
        ValueError: If an argument is < 1.
    """
    m = _check_positive_int("modes", modes)
    n_layers = _check_positive_int("layers", layers)
    n_in = _check_positive_int("n_in", n_in)
    n_out = _check_positive_int("n_out", n_out)
    return sum(hybrid_layer_counts(m, n_layers, n_in, n_out).values())


def hybrid_layer_counts(modes: int, layers: int, n_in: int = 8,
                        n_out: int = 4) -> dict[str, int]:
    """The hybrid's parameters per part (docs/method.md §2.8; the inset of the paper's Fig. 1d):
    ``input`` ``5M(n_in + 1)`` (the dense encoding layer), ``cv`` ``L (2M(M-1) + 7M)``,
    ``output`` ``n_out (M + 1)``; they add up to :func:`hybrid_parameter_count`."""
    m = _check_positive_int("modes", modes)
    n_layers = _check_positive_int("layers", layers)
    n_in = _check_positive_int("n_in", n_in)
    n_out = _check_positive_int("n_out", n_out)
    return {"input": 5 * m * (n_in + 1), "cv": n_layers * cv_layer_parameter_count(m),
            "output": n_out * (m + 1)}


def equivalent_classical_layer_size(modes: int, n_in: int, n_out: int) -> int:
    """Width of a dense layer matched to one CV layer (docs/method.md §3, the authors' code).

    ``ceil((q + M * n_out) / (n_in + n_out + 1))`` with ``q = 7M + 2M(M-1)``. The formula is copied
    verbatim from ``utilities.get_equivalent_classical_layer_size``; ``n_in``/``n_out`` are the
    neighbouring layer widths it is given (see :func:`classical_widths`).

    Raises:
        TypeError: If an argument is not an int.
        ValueError: If an argument is < 1.
    """
    m = _check_positive_int("modes", modes)
    n_in = _check_positive_int("n_in", n_in)
    n_out = _check_positive_int("n_out", n_out)
    q = cv_layer_parameter_count(m)
    return _ceil_div(q + m * n_out, n_in + n_out + 1)


def classical_widths(modes: int, layers: int, n_in: int = 8, n_out: int = 4) -> tuple[int, ...]:
    """All layer widths, input to output, of the size-matched classical network (docs/method.md §3).

    With ``eq = equivalent_classical_layer_size``, the network is ``n_in -> 5M`` (the input Dense
    layer, as in the hybrid net) followed by ``L`` hidden layers and ``Dense(n_out)``:

    - ``h0 = eq(M, 5M, M)`` is always the first hidden layer;
    - ``L == 1``: ``[n_in, 5M, h0, n_out]``;
    - ``L == 2``: ``h1 = eq(M, h0, M)``, giving ``[n_in, 5M, h0, h1, n_out]``;
    - ``L >= 3``: ``l1 = eq(M, h0, M)``, ``l2 = eq(M, l1, l1)`` and ``last = eq(M, l2, M)``,
      giving ``[n_in, 5M, h0, l1, (L-3) x l2, last, n_out]``.

    This is the literal reading of §3 and reproduces all 25 classical sizes in its table, e.g.
    ``M=1, L=1 -> (8, 5, 2, 4)`` (69), ``M=2, L=1 -> (8, 10, 2, 4)`` (124),
    ``M=3, L=2 -> (8, 15, 3, 6, 4)`` (235) and ``M=5, L=5 -> (8, 25, 4, 10, 6, 6, 9, 4)`` (590).
    The quirk (A20) is kept: ``last`` uses ``l2`` as its input width even for ``L == 3``, where no
    ``l2`` layer exists. The matching arguments always use ``M``, never ``n_out``, as in the code.

    Raises:
        TypeError: If an argument is not an int.
        ValueError: If an argument is < 1.
    """
    m = _check_positive_int("modes", modes)
    n_layers = _check_positive_int("layers", layers)
    n_in = _check_positive_int("n_in", n_in)
    n_out = _check_positive_int("n_out", n_out)
    width_in = 5 * m
    h0 = equivalent_classical_layer_size(m, width_in, m)
    if n_layers == 1:
        hidden = [h0]
    elif n_layers == 2:
        hidden = [h0, equivalent_classical_layer_size(m, h0, m)]
    else:
        l1 = equivalent_classical_layer_size(m, h0, m)
        l2 = equivalent_classical_layer_size(m, l1, l1)
        last = equivalent_classical_layer_size(m, l2, m)
        hidden = [h0, l1, *([l2] * (n_layers - 3)), last]
    return (n_in, width_in, *hidden, n_out)


def classical_parameter_count(modes: int, layers: int, n_in: int = 8, n_out: int = 4) -> int:
    """Total parameters (weights and biases) of the classical network of :func:`classical_widths`.

    ``sum((w_in + 1) * w_out)`` over consecutive widths (docs/method.md §3); e.g. 124 for
    ``M=2, L=1``.

    Raises:
        TypeError: If an argument is not an int.
        ValueError: If an argument is < 1.
    """
    widths = classical_widths(modes, layers, n_in, n_out)
    return sum((w_in + 1) * w_out for w_in, w_out in zip(widths[:-1], widths[1:], strict=True))


_COUNTERS: dict[str, Callable[[int, int], int]] = {
    "hybrid": hybrid_parameter_count,
    "classical": classical_parameter_count,
}


def count_parameters(kind: str, modes: int, layers: int) -> int:
    """Parameter count of a ``"hybrid"`` (§2.8) or ``"classical"`` (§3) network, 8 in / 4 out.

    Raises:
        ValueError: If ``kind`` is unknown, or ``modes`` or ``layers`` is < 1.
        TypeError: If ``modes`` or ``layers`` is not an int.
    """
    try:
        counter = _COUNTERS[kind]
    except (KeyError, TypeError):
        raise ValueError(f"unknown kind {kind!r}; expected one of {sorted(_COUNTERS)}") from None
    return counter(modes, layers)
