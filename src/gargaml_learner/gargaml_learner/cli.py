"""The `gargaml` command line.

Each subcommand lives in the module that owns its logic and exposes
`register(subparsers)`, which adds its parser and sets `func` (called with the
parsed arguments, returns an exit code). Modules are imported only when their
subcommand is used, so `gargaml bag info` does not import torch.
"""
from __future__ import annotations

import argparse
import errno
import importlib
import sys

# subcommand -> module that implements it (module.register(subparsers))
SUBCOMMANDS = {
    "train": "gargaml_learner.ros.train_cli",
    "sim": "fetch_sim_node.cli",
    "bag": "gargaml_learner.bag.cli",
    "goal": "gargaml_learner.ros.goal_cli",
    "run": "gargaml_learner.ros.run_cli",
    "demo": "fetch_sim_node.demo",
    "experiment": "gargaml_learner.experiment.cli",
}


def build_parser(only: str | None = None) -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="gargaml", description=__doc__.splitlines()[0])
    subparsers = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name, module_name in SUBCOMMANDS.items():
        if only is not None and name != only:
            subparsers.add_parser(name, help=f"(see gargaml {name} --help)")
            continue
        importlib.import_module(module_name).register(subparsers)
    return parser


def main(argv: list[str] | None = None) -> int:
    from .console import guard_stdout
    previous = sys.stdout
    guard = guard_stdout()
    try:
        return _main(argv)
    finally:
        if sys.stdout is guard:  # called in-process (tests): leave sys.stdout as found
            sys.stdout = previous


def _main(argv: list[str] | None) -> int:
    from .console import StdoutError, discard_stdout
    try:
        try:
            rc = _dispatch(sys.argv[1:] if argv is None else argv)
        finally:
            sys.stdout.flush()  # inside the try: a closed pipe raises here, not at interpreter exit
        return rc
    except (StdoutError, BrokenPipeError) as e:  # BrokenPipeError: a stream taken before the guard
        # point stdout at /dev/null so that the final flush cannot raise again
        discard_stdout()
        if e.errno == errno.EPIPE:
            # `gargaml bag info B | head -3`: the reader left; say nothing more, like coreutils
            return 141  # 128 + SIGPIPE
        print(f"error: cannot write to standard output: {e.strerror or e}", file=sys.stderr)
        return 1


def _dispatch(argv: list[str]) -> int:
    command = next((a for a in argv if not a.startswith("-")), None)
    parser = build_parser(only=command if command in SUBCOMMANDS else None)
    if command not in SUBCOMMANDS:
        parser.print_help()
        return 0 if not argv or argv[0] in ("-h", "--help") else 2
    args = parser.parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except KeyboardInterrupt:
        return 130


def train_main() -> int:
    """Entry point of `ros2 run gargaml_learner train`."""
    return main(["train", *sys.argv[1:]])


if __name__ == "__main__":
    sys.exit(main())
