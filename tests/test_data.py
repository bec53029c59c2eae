"""Tests for hybridcv.data: the docs/method.md §1 dataset and the §7 SVM baseline."""

from __future__ import annotations

import numpy as np
import pytest

from hybridcv import data
from hybridcv.data import (
    FAILED_THRESHOLD,
    N_CLASSES,
    N_FEATURES,
    WELL_TRAINED_THRESHOLD,
    Dataset,
    load_dataset,
    one_hot,
    svm_baseline,
)


@pytest.fixture(scope="module")
def ds() -> Dataset:
    """The cached dataset."""
    return load_dataset()


def test_constants() -> None:
    """§1, §7 and A12 constants."""
    assert N_FEATURES == 8
    assert N_CLASSES == 4
    assert WELL_TRAINED_THRESHOLD == 0.72
    assert FAILED_THRESHOLD == 0.30


def test_shapes_and_dtypes(ds: Dataset) -> None:
    """700/300 split of 1000 samples with 8 float32 features and int32 labels."""
    expected = {
        "x_train": (700, 8),
        "y_train": (700,),
        "x_val": (300, 8),
        "y_val": (300,),
        "x_all": (1000, 8),
        "y_all": (1000,),
    }
    for name, shape in expected.items():
        arr = getattr(ds, name)
        assert isinstance(arr, np.ndarray), name
        assert arr.shape == shape, name
        assert arr.dtype == (np.float32 if name.startswith("x") else np.int32), name


def test_class_counts(ds: Dataset) -> None:
    """[SIM] class counts of §1, overall and per split (stratified)."""
    assert np.bincount(ds.y_all).tolist() == [251, 250, 254, 245]
    assert np.bincount(ds.y_train).tolist() == [176, 175, 178, 171]
    assert np.bincount(ds.y_val).tolist() == [75, 75, 76, 74]


def test_features_span_unit_interval(ds: Dataset) -> None:
    """MinMaxScaler is fitted on all 1000 samples: every feature spans exactly [0, 1]."""
    assert ds.x_all.min(axis=0).tolist() == [0.0] * 8
    assert ds.x_all.max(axis=0).tolist() == [1.0] * 8
    for x in (ds.x_train, ds.x_val):
        assert x.min() >= 0.0 and x.max() <= 1.0


def test_split_partitions_all_samples(ds: Dataset) -> None:
    """Train and validation together are exactly the 1000 scaled samples."""
    split = np.concatenate([ds.x_train, ds.x_val])
    labels = np.concatenate([ds.y_train, ds.y_val])
    order_split = np.lexsort(split.T[::-1])
    order_all = np.lexsort(ds.x_all.T[::-1])
    np.testing.assert_array_equal(split[order_split], ds.x_all[order_all])
    np.testing.assert_array_equal(labels[order_split], ds.y_all[order_all])


def test_deterministic_and_cached(ds: Dataset) -> None:
    """A fresh rebuild equals the cached one; repeated calls return the same object."""
    assert load_dataset() is ds
    data._load_dataset.cache_clear()
    try:
        fresh = load_dataset()
        for name in ("x_train", "y_train", "x_val", "y_val", "x_all", "y_all"):
            np.testing.assert_array_equal(getattr(fresh, name), getattr(ds, name))
    finally:
        data._load_dataset.cache_clear()


def test_cached_arrays_read_only(ds: Dataset) -> None:
    """Cached arrays cannot be mutated in place."""
    with pytest.raises(ValueError):
        ds.x_train[0, 0] = 2.0


def test_one_hot() -> None:
    """one_hot maps labels to float32 indicator rows; bad labels raise."""
    out = one_hot(np.array([0, 3, 1], dtype=np.int32))
    assert out.dtype == np.float32
    np.testing.assert_array_equal(out, [[1, 0, 0, 0], [0, 0, 0, 1], [0, 1, 0, 0]])
    assert one_hot(np.array([1]), n_classes=2).tolist() == [[0.0, 1.0]]
    with pytest.raises(ValueError, match="4"):
        one_hot(np.array([4]))
    with pytest.raises(ValueError, match="integers"):
        one_hot(np.array([0.5]))


def test_svm_baseline() -> None:
    """§7: LinearSVC(C=1) recomputes to ~0.743 train / 0.740 validation (the paper says 0.72)."""
    scores = svm_baseline()
    print(f"SVM baseline: {scores}")
    assert set(scores) == {"train_accuracy", "val_accuracy", "split"}
    assert abs(scores["val_accuracy"] - 0.74) <= 0.01
    assert abs(scores["train_accuracy"] - 0.743) <= 0.01
    scores["val_accuracy"] = -1.0  # the returned dict is a copy; the cache is unaffected
    assert svm_baseline()["val_accuracy"] != -1.0
