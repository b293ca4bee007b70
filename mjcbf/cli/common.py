"""What every subcommand shares: the parser class, the command record and
scene loading from command-line arguments."""

from __future__ import annotations

import argparse
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

from ..errors import MjcbfError

EXIT_USAGE = 2


class Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:  # one line, exit 2, like every other error
        prog = self.prog
        if message.startswith(prog):
            raise MjcbfError(message)
        raise MjcbfError(f"{prog}: {message}")


@dataclass(frozen=True)
class Command:
    """One subcommand.

    Attributes:
        help: One line for ``mjcbf --help``.
        description: The subcommand's own ``--help`` text.
        configure: Adds the subcommand's arguments to its parser.
        handler: Runs it; returns the exit status.
    """

    help: str
    description: str
    configure: Callable[[argparse.ArgumentParser], None]
    handler: Callable[[argparse.Namespace], int]


def add_scene_arguments(p: argparse.ArgumentParser) -> None:
    """SCENE, --agents, --seed, --method, --set (shared by run and view)."""
    p.add_argument("scene", help="scene file (.toml) or a built-in formation (circle)")
    p.add_argument("--agents", type=int, default=None,
                   help="number of agents of a built-in formation")
    p.add_argument("--seed", type=int, default=None, help="replaces the scene's seed")
    p.add_argument("--method", default=None, help="replaces the scene's method")
    p.add_argument("--set", dest="overrides", action="append", default=[],
                   metavar="KEY=VALUE",
                   help="override a scene key, e.g. params.alpha_vo=10 or timestep=0.01")


def load_cli_scene(args: argparse.Namespace):
    """The scene named by SCENE (a file or a built-in formation) with the
    command line's --agents, --set, --seed and --method applied."""
    from ..scene import builtin_scene, load_scene

    if args.seed is not None and args.seed < 0:
        raise MjcbfError(f"--seed: must be >= 0, got {args.seed}")
    src: object = args.scene
    path = Path(args.scene)
    overrides = list(args.overrides)
    if not path.suffix and not path.exists():
        src = builtin_scene(args.scene, args.agents)
    elif args.agents is not None:
        overrides = [f"formation.agents={args.agents}"] + overrides
    return load_scene(src, overrides=overrides, seed=args.seed, method=args.method)
