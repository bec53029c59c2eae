"""The API reference builds from the docstrings without a single pdoc warning
(``python docs/build_api.py``; issue 14, "What to build" 2)."""

from __future__ import annotations

import importlib.util
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _build_api():
    spec = importlib.util.spec_from_file_location("build_api", ROOT / "docs" / "build_api.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_api_reference_builds_without_warnings(tmp_path) -> None:
    build_api = _build_api()
    found = build_api.build(tmp_path)
    assert found == [], "pdoc warned:\n" + "\n".join(found)
    page = (tmp_path / "hybridcv" / "fock" / "simulation.html").read_text(encoding="utf-8")
    assert "simulate_jax" in page and "JaxSimulationResult" in page
    # every public module has its page, the first-hour API included
    for rel in ("hybridcv.html", "hybridcv/models/network.html", "hybridcv/train/step.html",
                "hybridcv/train/objective_fn.html", "hybridcv/records.html",
                "hybridcv/cli/app.html"):
        assert (tmp_path / rel).is_file(), rel
    assert "make_step" in (tmp_path / "hybridcv" / "train.html").read_text(encoding="utf-8")
    templates = (tmp_path / "hybridcv" / "circuits" / "templates.html").read_text(encoding="utf-8")
    for name in ("cv_neural_net_layers", "cv_neural_net_layers_shapes",
                 "init_cv_neural_net_layers", "cvqnn_layers_all"):
        assert name in templates, name
    assert not (tmp_path / "hybridcv" / "__main__.html").exists()


def test_strict_exit_status(tmp_path, monkeypatch, capsys) -> None:
    build_api = _build_api()
    monkeypatch.setattr(build_api, "build", lambda output: ["UserWarning: a bad reference"])
    assert build_api.main(["-o", str(tmp_path), "--strict"]) == 1
    assert build_api.main(["-o", str(tmp_path)]) == 0
    assert "a bad reference" in capsys.readouterr().err
    monkeypatch.setattr(build_api, "build", lambda output: [])
    assert build_api.main(["-o", str(tmp_path), "--strict"]) == 0


def test_every_public_circuits_name_has_a_docstring() -> None:
    """The circuit API is what SF and PennyLane users move to (docs/migrating.md): each public
    class and function of ``hybridcv.circuits`` states its operator, convention or shape in its
    own docstring (a class's, not one inherited)."""
    import inspect

    import hybridcv.circuits as circuits

    missing = []
    for name in circuits.__all__:
        obj = getattr(circuits, name)
        if not callable(obj):
            continue  # OPERATIONS, a table
        doc = obj.__dict__.get("__doc__") if inspect.isclass(obj) else obj.__doc__
        if not (doc and doc.strip()):
            missing.append(name)
    assert missing == []
