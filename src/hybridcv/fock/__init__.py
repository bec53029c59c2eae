"""Pure JAX kernels of CV circuits in a truncated Fock basis: gate matrices, applying them to
batched kets and density matrices (pure JAX or the native CPU kernel), photon loss, homodyne
sampling, moments, and circuits (no classes beyond plain records, no I/O).

Modules: ``conventions`` (hbar, dtypes, the x64 switch), ``gates`` (exact truncated gate
matrices), ``apply`` (contracting a gate into a ket or density matrix), ``circuit`` (op lists,
the template blocks, gate sequences and their one runner), ``kernel`` and ``native`` (which
kernel runs a gate sequence; the compiled CPU kernel), ``kets`` (pure-state readout),
``density`` (the density-matrix layout), ``photon_loss`` (the pure-loss channel), ``homodyne``
(x-quadrature density and sampling), ``moments`` (per-mode moments of either layout),
``simulate`` (the reference op format, checked and run: :func:`simulate` with NumPy out for
inspection, :func:`simulate_jax` with JAX arrays out, differentiable), ``wigner`` (Wigner
functions, NumPy, for figures and checks), ``validate`` (argument checks).

The rest of Strawberry Fields' Fock-backend set, as exact pure-JAX builders (wired into
circuits by the ``hybridcv.circuits`` package, one layer up): ``gates_sf`` (Pgate, Vgate,
Fouriergate), ``gates_two_mode`` (MZgate, S2gate, CKgate, CXgate, CZgate), ``interferometer``
(Interferometer(U) by Clements, PennyLane's angles), ``states`` (Vacuum, Coherent, Squeezed,
DisplacedSqueezed, Fock, Catstate, Thermal, Ket, DensityMatrix) and ``channels``
(ThermalLossChannel).

Measurements and functions of states, for kets and density matrices alike (issue 23):
``measure_base`` (the layouts, argument checks, :func:`check_trace`), ``measure_expect``
(quadrature means, covariance matrix, quadratic forms, mean photons, joint Fock probabilities),
``measure_samples`` (seeded homodyne at any angle, heterodyne, photon counting and threshold
detection with efficiency and dark counts) and ``measure_states`` (reduced states, purity,
fidelity, post-selection, the Wigner function of one mode).
"""

from hybridcv.fock import (
    channels,
    density,
    gates_sf,
    gates_two_mode,
    homodyne,
    interferometer,
    kets,
    measure_base,
    measure_expect,
    measure_samples,
    measure_states,
    moments,
    photon_loss,
    states,
)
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
from hybridcv.fock.conventions import DTYPES, HBAR, LOSS_GATE, real_dtype, x64_for
from hybridcv.fock.density import ket_to_dm, reduced_dm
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
from hybridcv.fock.homodyne import homodyne_density, sample_homodyne
from hybridcv.fock.kernel import KERNELS, kernel_summary, resolve_kernel
from hybridcv.fock.kets import (
    fock_probabilities,
    ket_reduced_dm,
    mean_photon,
    photon_variance,
    quad_p,
    quad_variances,
    quad_x,
    quad_x_all,
    trace,
)
from hybridcv.fock.measure_base import check_trace, state_trace
from hybridcv.fock.measure_expect import (
    covariance_matrix,
    fock_probs,
    ladder_moments,
    mean_photons,
    mean_vector,
    quadratic_expectation,
    quadrature_moments,
    second_moments,
)
from hybridcv.fock.measure_samples import (
    click_probabilities,
    count_probabilities,
    sample_clicks,
    sample_heterodyne,
    sample_homodyne_modes,
    sample_photon_counts,
)
from hybridcv.fock.measure_states import (
    PostSelection,
    fidelity,
    mode_wigner,
    post_select,
    reduced_state,
    state_purity,
)
from hybridcv.fock.moments import mode_moments, state_moments
from hybridcv.fock.native import apply_gates_native, native_available
from hybridcv.fock.op_list import parse_ops
from hybridcv.fock.photon_loss import apply_loss, loss_kraus
from hybridcv.fock.simulation import (
    JaxSimulationResult,
    SimulationResult,
    simulate,
    simulate_jax,
)

__all__ = [
    "DTYPES", "HBAR", "KERNELS", "LOSS_GATE", "Gate", "JaxSimulationResult", "Op",
    "SimulationResult", "apply_diagonal", "channels", "gates_sf", "gates_two_mode",
    "interferometer", "states",
    "apply_gates", "apply_gates_native", "apply_loss", "apply_matrix", "apply_to_dm",
    "apply_to_ket", "apply_two_mode_blocks", "beamsplitter", "beamsplitter_blocks",
    "coherent_column", "cv_layer_gates", "cv_layer_ops", "density", "displacement",
    "fock_probabilities", "homodyne", "homodyne_density", "hybrid_encoding_ops",
    "interferometer_ops", "kernel_summary", "kerr", "kerr_diag", "ket_reduced_dm", "ket_to_dm",
    "kets", "loss_kraus", "mean_photon", "mode_moments", "moments", "native_available",
    "photon_loss",
    "parse_ops", "photon_variance", "product_ket", "quad_p", "quad_variances", "quad_x",
    "quad_x_all", "real_dtype", "rectangular_mesh_pairs", "reduced_dm", "resolve_kernel",
    "rotation", "rotation_diag", "run_ops", "sample_homodyne", "simulate", "simulate_jax",
    "squeezing",
    "state_moments", "trace", "vacuum", "x64_for",
    # measurements (issue 23)
    "PostSelection", "check_trace", "click_probabilities", "count_probabilities",
    "covariance_matrix", "fidelity", "fock_probs", "ladder_moments", "mean_photons",
    "mean_vector", "measure_base", "measure_expect", "measure_samples", "measure_states",
    "mode_wigner", "post_select", "quadratic_expectation", "quadrature_moments",
    "reduced_state", "sample_clicks", "sample_heterodyne", "sample_homodyne_modes",
    "sample_photon_counts", "second_moments", "state_purity", "state_trace",
]
