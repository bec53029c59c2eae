"""ENOB noise analysis (paper-spec §8): ENOB <-> sigma, parameter groups and ranges, perturbing a
trained network, robustness curves and near-ideal bits. Pure functions of (key, params, bits);
no file I/O."""

from hybridcv.noise.curves import (
    DEFAULT_BITS,
    DEFAULT_DRAWS,
    NEAR_IDEAL_FRACTION,
    NearIdeal,
    RobustnessCurve,
    auto_bits_chunk,
    bits_grid,
    crossing,
    draw_keys,
    near_ideal,
    noisy_accuracies,
    robustness_curve,
)
from hybridcv.noise.enob import NOISELESS_BITS, check_bits, enob_to_sigma, sigma_to_enob
from hybridcv.noise.groups import (
    GATE_GROUPS,
    GROUPS,
    amplitude_range,
    available_groups,
    check_group,
    group_mask,
    leaf_groups,
    masked_sigma_tree,
    param_ranges,
    sigma_tree,
)
from hybridcv.noise.perturb import perturb, standard_normal_like

__all__ = [
    "DEFAULT_BITS", "DEFAULT_DRAWS", "GATE_GROUPS", "GROUPS", "NEAR_IDEAL_FRACTION",
    "NOISELESS_BITS", "NearIdeal", "RobustnessCurve", "amplitude_range", "auto_bits_chunk",
    "available_groups", "bits_grid", "check_bits", "check_group", "crossing", "draw_keys",
    "enob_to_sigma", "group_mask", "leaf_groups", "masked_sigma_tree", "near_ideal",
    "noisy_accuracies", "param_ranges", "perturb", "robustness_curve", "sigma_to_enob",
    "sigma_tree", "standard_normal_like",
]
