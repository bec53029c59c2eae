"""The cross-entropy takes integer labels or one-hot rows alike (issue 14, point 4: its
docstring and data.py's disagreed on which form it needs)."""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from hybridcv.data import one_hot
from hybridcv.train.loop import cross_entropy  # where the trainer takes it from

PROBS = jnp.asarray([[0.1, 0.2, 0.3, 0.4], [0.7, 0.1, 0.1, 0.1], [0.0, 1.0, 0.0, 0.0]])
Y = np.array([3, 0, 0], np.int32)
#: -log p[label], the last one clipped to 1e-7 as Keras does
EXPECTED = [-np.log(0.4), -np.log(0.7), -np.log(1e-7)]


def test_integer_labels_give_per_sample_losses() -> None:
    ce = cross_entropy(PROBS, jnp.asarray(Y))
    assert ce.shape == (3,)
    np.testing.assert_allclose(np.asarray(ce), EXPECTED, rtol=1e-6)


def test_one_hot_labels_give_the_same_losses() -> None:
    """data.one_hot's rows are accepted, and the loss is identical to the integer form."""
    hot = one_hot(Y)
    assert hot.shape == (3, 4)
    ce = cross_entropy(PROBS, hot)
    np.testing.assert_allclose(np.asarray(ce), EXPECTED, rtol=1e-6)
    np.testing.assert_array_equal(np.asarray(ce), np.asarray(cross_entropy(PROBS, Y)))


def test_soft_labels_and_jit() -> None:
    soft = jnp.asarray([[0.0, 0.0, 0.5, 0.5]] * 3)
    ce = jax.jit(cross_entropy)(PROBS, soft)
    np.testing.assert_allclose(float(ce[0]), -0.5 * (np.log(0.3) + np.log(0.4)), rtol=1e-6)
    g = jax.grad(lambda p: jnp.mean(cross_entropy(p, Y)))(PROBS)
    np.testing.assert_allclose(float(g[0, 3]), -1 / (3 * 0.4), rtol=1e-5)


@pytest.mark.parametrize("labels, match", [
    (np.array([3.0, 0.0, 0.0]), r"integer class indices of shape \(3,\) or one-hot"),
    (np.array([[1, 0, 0, 0]] * 3), r"got shape \(3, 4\), dtype int"),
    (np.array([1, 2], np.int32), r"got shape \(2,\)"),
    (np.array([4, 0, 0], np.int32), r"labels must lie in \[0, 4\), got range \[0, 4\]"),
    (np.array([-1, 0, 0], np.int32), r"got range \[-1, 0\]"),
])
def test_bad_labels_are_named(labels, match) -> None:
    with pytest.raises(ValueError, match=match):
        cross_entropy(PROBS, labels)


def test_public_name() -> None:
    import hybridcv.train
    from hybridcv.train.objective_fn import cross_entropy as home

    assert hybridcv.train.cross_entropy is home is cross_entropy
