"""Pure JAX kernels for CV circuits in a truncated Fock basis: gates, contraction, measurement."""

from hybridcv.fock.apply import (
    apply_diagonal,
    apply_matrix,
    apply_to_dm,
    apply_to_ket,
    apply_two_mode_blocks,
)
from hybridcv.fock.circuit import (
    Gate,
    Op,
    apply_gates,
    cv_layer_gates,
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
from hybridcv.fock.kernel import KERNELS, kernel_summary, resolve_kernel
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
from hybridcv.fock.native import apply_gates_native, native_available
from hybridcv.fock.simulate import SimulationResult, parse_ops, simulate

__all__ = [
    "apply_diagonal", "apply_gates", "apply_gates_native", "apply_loss", "apply_matrix",
    "apply_to_dm", "apply_to_ket", "apply_two_mode_blocks", "beamsplitter", "beamsplitter_blocks",
    "coherent_column", "cv_layer_gates", "cv_layer_ops", "displacement", "fock_probabilities",
    "Gate", "homodyne_density", "hybrid_encoding_ops", "interferometer_ops", "kernel_summary",
    "KERNELS", "kerr", "kerr_diag", "ket_to_dm", "loss_kraus", "mean_photon", "native_available",
    "Op", "parse_ops", "photon_variance", "product_ket", "quad_p", "quad_variances", "quad_x",
    "quad_x_all", "rectangular_mesh_pairs", "resolve_kernel", "rotation", "rotation_diag",
    "run_ops", "sample_homodyne", "simulate", "SimulationResult", "squeezing", "trace", "vacuum",
]
