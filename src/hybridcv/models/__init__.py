"""Hybrid CV and classical network models, and their parameter counts."""

from hybridcv.models.amax import find_a_max, resolve_a_max
from hybridcv.models.counting import (
    classical_parameter_count,
    classical_widths,
    count_parameters,
    hybrid_parameter_count,
)
from hybridcv.models.network import clip_params, forward, init_params, l1_amplitudes
from hybridcv.models.spec import ClassicalSpec, HybridSpec, make_spec, spec_from_dict

__all__ = ["ClassicalSpec", "HybridSpec", "classical_parameter_count", "classical_widths",
           "clip_params", "count_parameters", "find_a_max", "forward", "hybrid_parameter_count",
           "init_params", "l1_amplitudes", "make_spec", "resolve_a_max", "spec_from_dict"]
