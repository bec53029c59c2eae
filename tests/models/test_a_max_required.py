"""A hybrid network runs with the spec's a_max, or refuses to run: never a silent NaN (issue 14,
point 1: ``forward(spec, params, x)`` used to ignore ``spec.a_max`` and build the encoding scale
``[None, 2pi, ...]``)."""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from hybridcv.models import (
    HybridSpec,
    forward,
    hybrid_forward,
    init_params,
    make_forward,
)
from hybridcv.models.hybrid import encoding_scale

A_MAX = 0.2
SPEC = HybridSpec(2, 1, cutoff=5, a_max=A_MAX)
BARE = HybridSpec(2, 1, cutoff=5)  # a_max=None


def _batch() -> jax.Array:
    return jnp.asarray(np.random.default_rng(3).uniform(0, 1, (4, 8)), jnp.float32)


def test_forward_takes_the_specs_a_max() -> None:
    """forward(spec with a_max) == forward(spec without, a_max=...) and is finite."""
    params = init_params(SPEC, jax.random.PRNGKey(0))
    x = _batch()
    from_spec = forward(SPEC, params, x)
    explicit = forward(BARE, params, x, A_MAX)
    assert np.all(np.isfinite(np.asarray(from_spec.probs)))
    np.testing.assert_array_equal(np.asarray(from_spec.probs), np.asarray(explicit.probs))
    np.testing.assert_array_equal(np.asarray(from_spec.xq), np.asarray(explicit.xq))
    np.testing.assert_allclose(np.asarray(from_spec.probs).sum(-1), 1.0, rtol=1e-5)
    # a_max is used: another a_max gives other <x>
    other = forward(BARE, params, x, 2 * A_MAX)
    assert np.max(np.abs(np.asarray(other.xq) - np.asarray(from_spec.xq))) > 1e-3
    # the same through the lower-level and the chosen forward functions
    np.testing.assert_array_equal(np.asarray(hybrid_forward(SPEC, params, x).probs),
                                  np.asarray(explicit.probs))
    np.testing.assert_array_equal(np.asarray(make_forward(SPEC, None)(params, x, None).probs),
                                  np.asarray(explicit.probs))


def test_explicit_a_max_wins_over_the_spec() -> None:
    params = init_params(SPEC, jax.random.PRNGKey(0))
    x = _batch()
    np.testing.assert_array_equal(np.asarray(forward(SPEC, params, x, 0.3).probs),
                                  np.asarray(forward(BARE, params, x, 0.3).probs))


def test_encoding_scale_from_the_spec() -> None:
    np.testing.assert_allclose(encoding_scale(SPEC), [A_MAX, 2 * np.pi, A_MAX, 2 * np.pi,
                                                      2 * np.pi] * 2)


@pytest.mark.parametrize("call", [
    lambda p, x: forward(BARE, p, x),
    lambda p, x: hybrid_forward(BARE, p, x),
    lambda p, x: make_forward(BARE, None),
    lambda p, x: init_params(BARE, jax.random.PRNGKey(0)),
    lambda p, x: encoding_scale(BARE),
])
def test_no_a_max_is_a_clear_error(call) -> None:
    """Neither a_max nor spec.a_max: a ValueError that names the fix, before any NaN."""
    params = init_params(SPEC, jax.random.PRNGKey(0))
    with pytest.raises(ValueError, match=r"needs a_max .*resolve_a_max") as exc:
        call(params, _batch())
    assert "HybridSpec(..., a_max=...)" in str(exc.value)


@pytest.mark.parametrize("bad", [float("nan"), 0.0, -0.5, float("inf")])
def test_bad_a_max_is_named(bad) -> None:
    params = init_params(SPEC, jax.random.PRNGKey(0))
    with pytest.raises(ValueError, match="a_max must be a finite number > 0"):
        forward(BARE, params, _batch(), bad)


def test_require_a_max_returns_the_value() -> None:
    from hybridcv.models import require_a_max

    assert require_a_max(SPEC) == A_MAX
    assert require_a_max(BARE, 0.3) == 0.3
    assert require_a_max(SPEC, np.float32(0.25)) == np.float32(0.25)
