"""Build hybridcv's API reference from its docstrings with pdoc: ``python docs/build_api.py``.

Writes HTML for every public module of the installed ``hybridcv`` package to ``docs/api/``
(ignored by git; open ``docs/api/index.html``), or to ``--output DIR``. Docstrings are read as
reStructuredText (``:func:`name``` links to the documented name). Every warning pdoc emits (a
module that fails to import, a reference it cannot resolve, ...) is printed, and with
``--strict`` (what tests/test_api_docs.py checks) any warning is exit status 1.
"""

from __future__ import annotations

import argparse
import importlib
import pkgutil
import sys
import warnings
from pathlib import Path

DEFAULT_OUTPUT = Path(__file__).resolve().parent / "api"
PACKAGE = "hybridcv"


def modules() -> list[str]:
    """Every public module of the package, packages first: a package's ``__all__`` lists its
    public names, not its submodules, so pdoc is given each module by name. Private ones
    (``_name``) and the command-line entry point ``__main__`` are left out."""
    pkg = importlib.import_module(PACKAGE)
    names = [PACKAGE]
    for info in pkgutil.walk_packages(pkg.__path__, prefix=f"{PACKAGE}."):
        if not any(part.startswith("_") for part in info.name.split(".")):
            names.append(info.name)
    return names


def specs(names: list[str]) -> list[str]:
    """The fewest module specs that make pdoc document every module of ``names`` once: pdoc
    adds a package's submodules itself (those its ``__all__`` names, or all without one), and a
    module given twice is a warning."""
    import pdoc.extract

    covered: set[str] = set()
    out = []
    for name in names:
        if name in covered:
            continue
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # the real build below reports every warning
            covered.update(pdoc.extract.walk_specs([name]))
        out.append(name)
    return out


def _namedtuple_modules(names: list[str]) -> None:
    """Let pdoc resolve the constructor signatures of ``typing.NamedTuple`` classes: their
    generated ``__new__`` belongs to no module (``namedtuple_Name``), so the postponed
    annotations (``from __future__ import annotations``) of fields such as ``Any`` could not
    be evaluated; pointing ``__new__.__module__`` at the defining module fixes that."""
    for name in names:
        for obj in vars(importlib.import_module(name)).values():
            new = getattr(obj, "__new__", None)
            if (isinstance(obj, type) and issubclass(obj, tuple) and hasattr(obj, "_fields")
                    and str(getattr(new, "__module__", "")).startswith("namedtuple_")):
                new.__module__ = obj.__module__


def build(output: Path = DEFAULT_OUTPUT) -> list[str]:
    """Render the reference into ``output``; returns pdoc's warnings, one line each."""
    try:
        import pdoc
        import pdoc.render
    except ImportError as exc:  # pragma: no cover - the test extra installs it
        raise SystemExit(f"pdoc is not installed ({exc}): pip install '.[test]' or "
                         "pip install pdoc") from None
    pdoc.render.configure(docformat="restructuredtext", footer_text=f"{PACKAGE} API reference",
                          search=True, show_source=False)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        names = modules()
        _namedtuple_modules(names)
        pdoc.pdoc(*specs(names), output_directory=Path(output))
    return [f"{w.category.__name__}: {w.message}" for w in caught]


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("-o", "--output", type=Path, default=DEFAULT_OUTPUT,
                        help=f"folder for the HTML (default: {DEFAULT_OUTPUT})")
    parser.add_argument("--strict", action="store_true",
                        help="exit with status 1 when pdoc emits any warning")
    args = parser.parse_args(argv)
    found = build(args.output)
    for line in found:
        print(line, file=sys.stderr)
    print(f"API reference: {args.output / 'index.html'} ({len(found)} warning(s))")
    return 1 if found and args.strict else 0


if __name__ == "__main__":
    sys.exit(main())
