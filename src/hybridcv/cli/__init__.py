"""The command line: ``hybridcv <command> ...`` (also ``python -m hybridcv``), thin commands over
the library.

Each command lives in its own module ``hybridcv.cli.<name>_cmd`` exposing ``register(subparsers)``;
:mod:`hybridcv.cli.app` builds the parser from the list of those modules. Commands are thin: they
parse, call one library function and write results. Importing a command module is cheap (JAX and
friends are imported inside ``run``), so ``hybridcv --help`` is fast.
"""

from hybridcv.cli.app import main

__all__ = ["main"]
