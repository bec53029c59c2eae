"""Trained circuits out to other tools and back: a record's hybrid network as a Strawberry Fields
Blackbird program or PennyLane ``CVNeuralNetLayers`` arrays, with its classical layers and a
manifest, and an export folder rebuilt into a network.

Modules: ``blackbird`` (writing and parsing Blackbird), ``pennylane`` (the weight arrays),
``bundle`` (export folders: write, select the record, load back).
"""

from hybridcv.export.blackbird import (
    BlackbirdProgram,
    FreeParameter,
    cv_from_ops,
    network_ops,
    ops_to_reference,
    parse_blackbird,
    to_blackbird,
)
from hybridcv.export.bundle import (
    FORMATS,
    ExportedNetwork,
    export_network,
    export_record,
    load_exported,
    record_network,
    select_record,
)
from hybridcv.export.pennylane import PENNYLANE_ORDER, pennylane_arrays, pennylane_shapes

__all__ = ["FORMATS", "PENNYLANE_ORDER", "BlackbirdProgram", "ExportedNetwork", "FreeParameter",
           "cv_from_ops", "export_network", "export_record", "load_exported", "network_ops",
           "ops_to_reference", "parse_blackbird", "pennylane_arrays", "pennylane_shapes",
           "record_network", "select_record", "to_blackbird"]
