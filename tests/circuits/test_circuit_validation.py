"""Bad input is refused when an operation is made or added: one line, ValueError/TypeError,
naming the operation and the value."""

from __future__ import annotations

import math

import numpy as np
import pytest

from hybridcv.circuits import (
    BSgate,
    Circuit,
    Coherent,
    DensityMatrix,
    Dgate,
    Fock,
    Interferometer,
    Ket,
    LossChannel,
    Param,
    S2gate,
    Sgate,
    Thermal,
    ThermalLossChannel,
    Vgate,
)


def _one_line(exc_info) -> str:
    msg = str(exc_info.value)
    assert "\n" not in msg
    return msg


def test_unknown_gate_in_from_ops():
    with pytest.raises(ValueError, match=r"op 1: unknown gate 'Xgate'") as e:
        Circuit.from_ops([{"gate": "Sgate", "params": [0.1], "modes": [0]},
                          {"gate": "Xgate", "params": [0.1], "modes": [0]}], 1, 4)
    _one_line(e)
    with pytest.raises(ValueError, match=r"op 0 \(Sgate\): mode 3 out of range"):
        Circuit.from_ops([{"gate": "Sgate", "params": [0.1, 0.0], "modes": [3]}], 2, 4)
    with pytest.raises(TypeError, match=r"op 0 \(Rgate\): takes parameters \('theta',\)"):
        Circuit.from_ops([{"gate": "Rgate", "params": [0.1, 0.2], "modes": [0]}], 1, 4)
    with pytest.raises(ValueError, match=r"op 0 \(Interferometer\): theta needs 1 value"):
        Circuit.from_ops([{"gate": "Interferometer", "modes": [0, 1],
                           "params": {"theta": [], "phi": [0.1], "varphi": [0, 0]}}], 2, 4)


def test_modes():
    c = Circuit(2, 4)
    with pytest.raises(ValueError, match=r"^Sgate: mode 2 out of range; the circuit has modes "
                                         r"0\.\.1$") as e:
        c.append(Sgate(0.1), 2)
    _one_line(e)
    with pytest.raises(ValueError, match=r"BSgate: the same mode appears twice in modes \[1, 1\]"):
        with c.context as q:
            BSgate(0.1) | (q[1], q[1])
    with pytest.raises(ValueError, match="S2gate acts on 2 mode"):
        c.append(S2gate(0.1), 0)
    with pytest.raises(TypeError, match="mode 0.5 is not an int"):
        c.append(Sgate(0.1), 0.5)
    with pytest.raises(ValueError, match="Sgate: give the modes"):
        c.append(Sgate(0.1))
    with pytest.raises(TypeError, match="outside `with circuit.context"):
        Sgate(0.1) | 0
    assert len(c) == 0  # nothing refused was added


@pytest.mark.parametrize("bad,exc,match", [
    (math.nan, ValueError, "must be finite"),
    (math.inf, ValueError, "must be finite"),
    (np.array([0.1, np.nan]), ValueError, "must be finite"),
    (0.3 + 0.1j, TypeError, "must be real"),
    (np.array([0.1, 0.2j]), TypeError, "must be real"),
    ("0.3", TypeError, "must be a real number"),
    (True, TypeError, "must be a real number"),
    (np.zeros((2, 2)), ValueError, r"must be a scalar or a \(batch,\) array"),
])
def test_parameter_values(bad, exc, match):
    with pytest.raises(exc, match=f"^Dgate: parameter r {match}") as e:
        Dgate(bad)
    _one_line(e)
    with pytest.raises(exc, match=f"^S2gate: parameter phi {match}"):
        S2gate(0.1, bad)


def test_preparation_after_a_gate():
    c = Circuit(2, 5).append(Sgate(0.1), 0)
    with pytest.raises(ValueError, match=r"^Coherent on mode 0: a preparation must come before "
                                         r"every gate on its mode, but Sgate\(0.1, 0\) \| "
                                         r"\(q\[0\]\) is earlier$"):
        c.append(Coherent(0.3), 0)
    c.append(Coherent(0.3), 1)  # another mode is still untouched
    with pytest.raises(ValueError, match="Fock on mode 1: the mode is already prepared"):
        c.append(Fock(1), 1)
    two = Circuit(2, 5).append(BSgate(), 0, 1)
    with pytest.raises(ValueError, match="Thermal on mode 1: a preparation must come before"):
        two.append(Thermal(0.1), 1)


def test_fock_level_and_cutoff():
    with pytest.raises(ValueError, match=r"^Fock\(5\): the cutoff 5 keeps levels 0\.\.4 only"):
        Circuit(1, 5).append(Fock(5), 0)
    Circuit(1, 6).append(Fock(5), 0)
    with pytest.raises(TypeError, match="Fock: n must be a non-negative int"):
        Fock(1.5)
    c = Circuit.from_ops([{"gate": "Fock", "params": [2.0], "modes": [0]}], 1, 4)
    assert c.ops[0].params == (2,)


def test_cubic_phase_convergence():
    with pytest.raises(ValueError, match=r"^Vgate\(3\): its matrix elements have not converged "
                                         r"at cutoff 6 \(\|gamma\| = 3 exceeds gamma_max = 2\)"):
        Circuit(1, 6).append(Vgate(3.0), 0)
    with pytest.raises(ValueError, match=r"Vgate\(2.5\)"):  # the largest of a per-sample array
        Circuit(1, 6).append(Vgate(np.array([0.1, -2.5])), 0)
    Circuit(1, 6).append(Vgate(3.0, gamma_max=3.0), 0)  # a finer grid converges
    Circuit(1, 6).append(Vgate(Param("g")), 0)  # checked when run with a value
    with pytest.raises(ValueError, match="gamma_max must be a positive number"):
        Vgate(0.1, gamma_max=-1.0)


def test_channel_and_state_values():
    with pytest.raises(ValueError, match=r"LossChannel: T=1.5 outside \[0, 1\]"):
        LossChannel(1.5)
    with pytest.raises(ValueError, match="ThermalLossChannel: nbar=-0.1 is negative"):
        ThermalLossChannel(0.5, -0.1)
    with pytest.raises(ValueError, match=r"^Ket on 2 mode\(s\): a ket at cutoff 4 has 2 axes"):
        Circuit(2, 4).append(Ket(np.ones(4)), 0, 1)
    with pytest.raises(ValueError, match=r"Ket on modes \[0\]: a 1-mode ket at cutoff 4 has "
                                         r"shape \(4,\)"):
        Circuit(1, 4).append(Ket(np.ones(5) / 5), 0)
    with pytest.raises(ValueError, match="DensityMatrix on modes .0.: the density matrix is not "
                                         "Hermitian"):
        Circuit(1, 3).append(DensityMatrix(np.triu(np.ones((3, 3)))), 0)
    with pytest.raises(ValueError, match="Interferometer: the matrix is not unitary"):
        Interferometer(np.ones((2, 2)))
    with pytest.raises(ValueError, match=r"Interferometer: a 2x2 unitary on 3 mode"):
        Circuit(3, 4).append(Interferometer(np.eye(2)), 0, 1, 2)
    with pytest.raises(TypeError, match="Interferometer: U must be a concrete"):
        Interferometer(Param("U"))


def test_circuit_arguments():
    with pytest.raises(ValueError, match="modes must be >= 1"):
        Circuit(0, 4)
    with pytest.raises(TypeError, match="cutoff must be an int"):
        Circuit(1, 4.0)
    with pytest.raises(TypeError, match="dtype must be complex64 or complex128"):
        Circuit(1, 4, dtype=np.float32)
    with pytest.raises(TypeError, match="Dgate takes 2 parameter"):
        Dgate.__mro__[1].__init__(Dgate.__new__(Dgate), 0.1)
    with pytest.raises(ValueError, match="mode 3 out of range"):
        Circuit(2, 4).append(Dgate(0.1), 0).run(kernel="xla").mean_photon(3)


def test_free_values_are_checked_when_run():
    c = Circuit(1, 4).append(LossChannel(Param("t")), 0)
    with pytest.raises(ValueError, match=r"LossChannel\(t\) \| \(q\[0\]\): T=1.2 outside"):
        c.run({"t": 1.2}, kernel="xla")
    c = Circuit(1, 4).append(Thermal(Param("n")), 0)
    with pytest.raises(ValueError, match="n=-1.0 is negative"):
        c.run({"n": -1.0}, kernel="xla")
    c = Circuit(1, 4).append(Dgate(Param("r")), 0)
    with pytest.raises(ValueError, match=r"parameter r must be finite"):
        c.run({"r": float("nan")}, kernel="xla")


def test_sizes_are_checked_before_allocation():
    from hybridcv.fock.memory import SizeError

    with pytest.raises(SizeError, match="Circuit: 40 modes at cutoff 10"):
        Circuit(40, 10)
    big = Circuit(9, 10).append(LossChannel(0.5), 0)  # a ket fits, its density matrix does not
    with pytest.raises(SizeError, match=r"Circuit.run \(9 modes, cutoff 10\).*density matrix"):
        big.run(kernel="xla")


def test_a_free_parameter_inside_an_angle_list_is_refused():
    """A Param among the angles of a list was accepted, then unknown to run (free_parameters
    did not see it): one Param stands for a whole angle array, or the angles are real."""
    from hybridcv.circuits import PennyLaneInterferometer

    with pytest.raises(TypeError, match=r"theta\[0\] is the free parameter"):
        PennyLaneInterferometer((Param("t"),), (0.1,), (0.0, 0.2))
    ok = PennyLaneInterferometer(Param("t"), (0.1,), (0.0, 0.2))
    assert ok.free_parameters() == {"t"}
