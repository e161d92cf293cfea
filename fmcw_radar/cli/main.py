"""Entry point of ``fmcw-radar``: one subcommand per module in ``fmcw_radar.cli.commands``.

Each command module defines ``register(subparsers) -> None``, adding its parser and setting
``func`` (``(args) -> int``, the exit status) with ``parser.set_defaults(func=...)``.
Exit status: 0 success, 1 runtime failure, 2 invalid input (bad configuration or arguments).
"""

from __future__ import annotations

import argparse
import importlib
import pkgutil
import sys
from collections.abc import Sequence

from fmcw_radar import __version__
from fmcw_radar.cli import commands
from fmcw_radar.core.config import ConfigError
from fmcw_radar.core.io import BagError


def build_parser() -> argparse.ArgumentParser:
    """Return the argument parser with every command module registered."""
    parser = argparse.ArgumentParser(
        prog='fmcw-radar', description='FMCW radar point clouds and displacement tracking.')
    parser.add_argument('--version', action='version', version=f'%(prog)s {__version__}')
    subparsers = parser.add_subparsers(dest='command', metavar='COMMAND', required=True)
    for module_info in sorted(pkgutil.iter_modules(commands.__path__), key=lambda m: m.name):
        module = importlib.import_module(f'{commands.__name__}.{module_info.name}')
        module.register(subparsers)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; return the exit status."""
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args))
    except ConfigError as error:
        print(f'error: {error}', file=sys.stderr)
        return 2
    except BagError as error:  # a bag a command did not handle itself (e.g. demo's own)
        print(f'error: {error}', file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        return 130


if __name__ == '__main__':
    sys.exit(main())
