"""Command line: ``mjcbf <command>``, one module per subcommand.

Every user error ends in one line ``mjcbf: error: <field>: <problem>`` on
stderr and exit status 2, without a traceback. Subcommands are entries of
:data:`COMMANDS` (built-ins here, others through the ``mjcbf.commands``
entry-point group), each a :class:`~mjcbf.cli.common.Command`.
"""

from __future__ import annotations

import os
import warnings
import sys
from typing import Sequence

from ..errors import MjcbfError
from ..registry import Registry
from .common import EXIT_USAGE, Command, Parser

COMMANDS: Registry[Command] = Registry(
    "command", "mjcbf.commands",
    {"run": "mjcbf.cli.run:COMMAND", "render": "mjcbf.cli.render:COMMAND",
     "plot": "mjcbf.cli.plot:COMMAND", "sweep": "mjcbf.cli.sweep:COMMAND",
     "view": "mjcbf.cli.view:COMMAND", "scenes": "mjcbf.cli.scenes:COMMAND",
     "compare": "mjcbf.cli.compare:COMMAND"},
    field="command")

ORDER = ("run", "render", "plot", "compare", "sweep", "view", "scenes")


def build_parser() -> Parser:
    from ..version import __version__

    parser = Parser(prog="mjcbf", description="CBF-VO multi-agent collision avoidance, "
                                              "simulated and contact-checked in MuJoCo")
    parser.add_argument("--version", action="version", version=f"mjcbf {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=Parser)
    names = [n for n in ORDER if n in COMMANDS] + [n for n in COMMANDS.names() if n not in ORDER]
    for name in names:
        cmd = COMMANDS.get(name)
        cmd.configure(sub.add_parser(name, help=cmd.help, description=cmd.description))
    return parser


def _one_line_warning(message, category, filename, lineno, line=None) -> str:
    # Warnings meant for the user (UserWarning) read as the errors do: one
    # line naming the field, without a source location.
    if issubclass(category, UserWarning):
        return f"mjcbf: warning: {message}\n"
    return _default_format(message, category, filename, lineno, line)


_default_format = warnings.formatwarning


def main(argv: Sequence[str] | None = None) -> int:
    os.environ.setdefault("MUJOCO_GL", "egl")
    warnings.formatwarning = _one_line_warning
    from ..numerics import restart_env

    env = restart_env()
    if env is not None:   # (MJCBF_NUMERICS=portable: numpy and OpenBLAS read theirs at load)
        args = list(sys.argv[1:] if argv is None else argv)
        os.execve(sys.executable, [sys.executable, "-m", "mjcbf", *args], env)
    try:
        parser = build_parser()
        args = parser.parse_args(argv)
        if args.command is None:
            parser.print_help()
            return EXIT_USAGE
        return COMMANDS.get(args.command).handler(args)
    except MjcbfError as exc:
        print(f"mjcbf: error: {exc}", file=sys.stderr)
        return EXIT_USAGE
    except KeyboardInterrupt:
        print("mjcbf: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:  # output piped into e.g. `head`, which closed it
        sys.stderr.close()
        return 0


__all__ = ["COMMANDS", "Command", "main", "build_parser"]
