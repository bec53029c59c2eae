"""The ``hybridcv`` command: argparse with one subcommand per ``hybridcv.cli.<name>_cmd`` module.

Each command module exposes ``register(subparsers)``, which adds its subparser and sets
``func=run`` with ``run(args) -> int``. Command modules import nothing heavy at top level (JAX is
imported inside ``run``), so building the parser for ``--help`` stays fast.

Exit codes: 0 success; 1 some training task failed (commands that train say which); 2 bad input
(argparse usage errors, and ``ValueError``/``TypeError``/``OSError``/``json.JSONDecodeError`` or
a missing optional dependency raised by a command, reported as one line
``hybridcv: error: <message>`` on stderr, without a traceback: a value out of range, a size that
cannot fit in memory, a damaged record, a result that overflowed); 3 every training run of the
command diverged (a non-finite loss or parameter; the records say status ``diverged``; when only
some did, a warning names them and the exit code is 0); 130 interrupted.

Messages of the library's ``hybridcv`` logger at level INFO and above (for example a new entry
in the a_max cache) are shown on stderr as ``hybridcv: <message>``; with ``--quiet`` only
warnings and errors.

One vocabulary for every command (:mod:`hybridcv.cli.common`): ``--output/-o`` where its files
go (always with a default, so never required; ``--out`` is a hidden alias), ``--json`` its
result as one JSON object on stdout, ``--quiet/-q`` nothing but warnings and errors, and
progress on stderr as a bar on a terminal or plain periodic lines when redirected.
"""

from __future__ import annotations

import argparse
import importlib
import json
import logging
import os
import shlex
import sys
from collections.abc import Sequence

from hybridcv import __version__
from hybridcv.cli.common import EXIT_DIVERGED  # noqa: F401 - 3: every run diverged
from hybridcv.errors import MissingDependencyError

PROG = "hybridcv"

#: Command modules under ``hybridcv.cli``, in the order ``--help`` lists them.
COMMANDS: list[str] = ["compare_cmd", "train_cmd", "amax_cmd", "simulate_cmd", "sweep_cmd",
                       "report_cmd", "noise_cmd", "export_cmd", "cutoff_cmd", "wigner_cmd",
                       "figures_cmd", "sensitivity_cmd", "claims_cmd"]

#: Errors that mean "bad input": one line on stderr and exit code 2. ``FileNotFoundError`` is an
#: ``OSError`` and ``json.JSONDecodeError`` a ``ValueError``; they are listed for the reader.
EXPECTED_ERRORS: tuple[type[BaseException], ...] = (
    ValueError, TypeError, FileNotFoundError, OSError, json.JSONDecodeError,
    MissingDependencyError,
)

EXIT_OK = 0
EXIT_FAILED = 1
EXIT_USAGE = 2
EXIT_INTERRUPTED = 130

DESCRIPTION = """\
hybridcv: exact, differentiable Fock-basis simulation of continuous-variable (photonic) circuits
in JAX, and the hybrid quantum-classical networks built on it.

Run "hybridcv COMMAND --help" for the options and input format of one command."""

EPILOG = """\
examples:
  hybridcv compare                               # the paper's A-vs-B comparison (main job)
  hybridcv train --kind hybrid --modes 2 --layers 1 --cutoff 11 --seeds 10 -o runs/A
  hybridcv simulate example                      # the circuit shipped with hybridcv
  hybridcv simulate circuit.json --modes 2 --cutoff 10 --dtype complex128

every command: --output/-o DIR where its files go (each has a default, shown in its --help),
--json its result as one JSON object on stdout, --quiet/-q nothing but warnings and errors;
progress goes to stderr, as a bar on a terminal and as plain lines when stderr is redirected.

exit status: 0 success, 1 a training task failed, 2 bad input (the message names the bad value:
a value out of range, a size that does not fit in memory, a damaged record file, a result that
overflowed), 3 every training run diverged (non-finite loss or parameters), 130 interrupted.
$HYBRIDCV_MEMORY_LIMIT (8G, 512M, off) replaces the available memory the size guard plans for."""


def build_parser() -> argparse.ArgumentParser:
    """The top-level parser with every command in :data:`COMMANDS` registered."""
    parser = argparse.ArgumentParser(
        prog=PROG,
        description=DESCRIPTION,
        epilog=EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("--version", action=_VersionAction,
                        help="print the version and the active Fock kernel, then exit")
    subparsers = parser.add_subparsers(
        dest="command", metavar="COMMAND", title="commands", required=True
    )
    for name in COMMANDS:
        module = importlib.import_module(f"hybridcv.cli.{name}")
        module.register(subparsers)
    for leaf in _leaf_parsers(parser):
        leaf.add_argument("--kernel", default=None, choices=["auto", "native", "xla"],
                          help="Fock kernel: auto (default; the native CPU kernel when built, "
                               "XLA on a GPU), native or xla; also $HYBRIDCV_KERNEL")
    return parser


class _StderrHandler(logging.Handler):
    """Library log messages as ``hybridcv: <message>`` on the current ``sys.stderr``."""

    def emit(self, record: logging.LogRecord) -> None:
        try:
            print(f"{PROG}: {record.getMessage()}", file=sys.stderr)
        except Exception:  # noqa: BLE001 - a log line must never break a command
            self.handleError(record)


def _show_library_log() -> None:
    log = logging.getLogger(PROG)
    if not any(isinstance(h, _StderrHandler) for h in log.handlers):
        log.addHandler(_StderrHandler(logging.INFO))
    if log.level == logging.NOTSET or log.level > logging.INFO:
        log.setLevel(logging.INFO)


class _VersionAction(argparse.Action):
    """``--version``: the package version and the kernel a run would use (imports JAX)."""

    def __init__(self, option_strings, dest=argparse.SUPPRESS, default=argparse.SUPPRESS,
                 help=None):
        super().__init__(option_strings, dest=dest, default=default, nargs=0, help=help)

    def __call__(self, parser, namespace, values, option_string=None):
        from hybridcv.fock.kernel import kernel_summary

        print(f"{PROG} {__version__}\n{kernel_summary()}")  # stdout, as argparse's version
        parser.exit()


def _leaf_parsers(parser: argparse.ArgumentParser) -> list[argparse.ArgumentParser]:
    """Every parser of a runnable command (the leaves of the subcommand tree)."""
    subs = [a for a in parser._actions if isinstance(a, argparse._SubParsersAction)]
    if not subs:
        return [parser]
    return [leaf for a in subs for p in a.choices.values() for leaf in _leaf_parsers(p)]


def _select_kernel(args: argparse.Namespace) -> None:
    """``--kernel`` (default ``$HYBRIDCV_KERNEL``, else ``auto``) becomes ``args.kernel``, which
    each command passes on explicitly (into its :class:`~hybridcv.train.description.Run`, or to
    the library function it calls); a kernel that cannot run here is bad input (exit 2) before
    any work starts. The environment is never changed."""
    from hybridcv.fock.kernel import check_kernel

    kernel = check_kernel(getattr(args, "kernel", None))
    if kernel == "native":
        from hybridcv.fock.kernel import resolve_kernel

        try:
            resolve_kernel(kernel)
        except RuntimeError as exc:
            raise ValueError(str(exc)) from None
    args.kernel = kernel


def _one_line(exc: BaseException) -> str:
    text = " ".join(str(exc).split())
    return text or type(exc).__name__


def _exit_code(code: object) -> int:
    """``SystemExit.code`` as an int (``None`` is success, a message is failure)."""
    if code is None:
        return EXIT_OK
    if isinstance(code, int):
        return code
    print(code, file=sys.stderr)
    return 1


def main(argv: Sequence[str] | None = None) -> int:
    """Run ``hybridcv`` with ``argv`` (default ``sys.argv[1:]``); returns the exit code.

    The console script calls ``sys.exit(main())``; ``python -m hybridcv`` does the same.
    """
    parser = build_parser()
    _show_library_log()
    try:
        args = parser.parse_args(None if argv is None else list(argv))
        args.command_line = shlex.join([PROG, *(sys.argv[1:] if argv is None else argv)])
    except SystemExit as exc:  # --help, --version and usage errors (code 2)
        return _exit_code(exc.code)
    if getattr(args, "quiet", False):  # library notes (a new a_max cache entry) too
        logging.getLogger(PROG).setLevel(logging.WARNING)
    try:
        _select_kernel(args)
        return int(args.func(args))
    except BrokenPipeError:  # the reader of stdout went away (``| head``): not our error
        try:
            sys.stdout = open(os.devnull, "w")  # noqa: SIM115 - no flush error at exit
        except OSError:
            pass
        return EXIT_OK
    except EXPECTED_ERRORS as exc:
        print(f"{PROG}: error: {_one_line(exc)}", file=sys.stderr)
        return EXIT_USAGE
    except KeyboardInterrupt:
        print(f"{PROG}: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED


if __name__ == "__main__":
    raise SystemExit(main())
