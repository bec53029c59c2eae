"""Pure JAX kernels for CV circuits in a truncated Fock basis: gates, contraction, measurement."""

from hybridcv.fock.apply import apply_diagonal, apply_matrix, apply_two_mode_blocks
from hybridcv.fock.circuit import (
    Op,
    apply_to_ket,
    cv_layer_ops,
    hybrid_encoding_ops,
    interferometer_ops,
    product_ket,
    rectangular_mesh_pairs,
    run_ops,
    vacuum,
)
from hybridcv.fock.gates import (
    beamsplitter,
    beamsplitter_blocks,
    coherent_column,
    displacement,
    kerr,
    kerr_diag,
    rotation,
    rotation_diag,
    squeezing,
)
from hybridcv.fock.measure import (
    fock_probabilities,
    mean_photon,
    photon_variance,
    quad_p,
    quad_variances,
    quad_x,
    quad_x_all,
    trace,
)
from hybridcv.fock.mixed import (
    apply_loss,
    homodyne_density,
    ket_to_dm,
    loss_kraus,
    sample_homodyne,
)
from hybridcv.fock.simulate import SimulationResult, parse_ops, simulate

__all__ = [
    "Op", "SimulationResult", "apply_diagonal", "apply_loss", "homodyne_density", "ket_to_dm",
    "loss_kraus", "sample_homodyne", "apply_matrix", "apply_to_ket",
    "apply_two_mode_blocks", "beamsplitter", "beamsplitter_blocks", "coherent_column",
    "cv_layer_ops", "displacement", "fock_probabilities", "hybrid_encoding_ops",
    "interferometer_ops", "kerr", "kerr_diag", "mean_photon", "parse_ops", "photon_variance",
    "product_ket", "quad_p", "quad_variances", "quad_x", "quad_x_all", "rectangular_mesh_pairs",
    "rotation", "rotation_diag", "run_ops", "simulate", "squeezing", "trace", "vacuum",
]
