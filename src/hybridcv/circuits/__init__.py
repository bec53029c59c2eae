"""Circuits for users of Strawberry Fields and PennyLane CV: typed operations with SF 0.23 names
and conventions (hbar = 2), a :class:`Circuit` built in SF's ``with prog.context as q:`` style or
by plain composition, and a pure, differentiable ``circuit.run(params)`` on the exact Fock-basis
kernels of :mod:`hybridcv.fock`.

Modules: ``ops`` (the operations and free parameters :class:`Param`), ``program`` (the
:class:`Circuit`), ``registers`` (SF's ``q[i]`` and the open contexts), ``execute`` (execution and
the :class:`Result`), ``convert`` (the reference op-list format of
:func:`hybridcv.fock.simulate`), ``draw`` (text and matplotlib), ``blackbird`` (SF's Blackbird
text, import and export), ``templates`` (PennyLane's ``CVNeuralNetLayers``: shapes, initialiser,
layers; docs/migrating.md).

Example::

    import jax
    from hybridcv.circuits import Circuit, Param, Sgate, S2gate, Kgate

    prog = Circuit(modes=2, cutoff=8)
    with prog.context as q:
        Sgate(Param("r")) | q[0]
        S2gate(0.2) | (q[0], q[1])
        Kgate(0.1) | q[1]
    n1 = lambda p: prog.run(p).mean_photon(1)
    jax.grad(n1)({"r": 0.3})
"""

from hybridcv.circuits.execute import Result, run
from hybridcv.circuits.ops import (
    OPERATIONS,
    BSgate,
    Catstate,
    CKgate,
    Coherent,
    CXgate,
    CZgate,
    DensityMatrix,
    Dgate,
    DisplacedSqueezed,
    Fock,
    Fouriergate,
    Interferometer,
    Ket,
    Kgate,
    LossChannel,
    MZgate,
    Operation,
    Param,
    PennyLaneInterferometer,
    Pgate,
    Rgate,
    S2gate,
    Sgate,
    Squeezed,
    Thermal,
    ThermalLossChannel,
    Vacuum,
    Vgate,
)
from hybridcv.circuits.program import Circuit
from hybridcv.circuits.registers import RegRef
from hybridcv.circuits.templates import (
    cv_neural_net_layers,
    cv_neural_net_layers_shapes,
    init_cv_neural_net_layers,
)

__all__ = [
    "OPERATIONS", "BSgate", "CKgate", "CXgate", "CZgate", "Catstate", "Circuit", "Coherent",
    "DensityMatrix", "Dgate", "DisplacedSqueezed", "Fock", "Fouriergate", "Interferometer",
    "Ket", "Kgate", "LossChannel", "MZgate", "Operation", "Param", "PennyLaneInterferometer",
    "Pgate", "RegRef", "Result", "Rgate", "S2gate", "Sgate", "Squeezed", "Thermal",
    "ThermalLossChannel", "Vacuum", "Vgate", "cv_neural_net_layers",
    "cv_neural_net_layers_shapes", "init_cv_neural_net_layers", "run",
]
