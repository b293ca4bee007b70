"""What every subcommand shares: the parser class, the command record and
scene loading from command-line arguments."""

from __future__ import annotations

import argparse
from dataclasses import dataclass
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
    """SCENE, --agents, --seed, --method, --set (shared by run and view).

    The help lists the registered formations, methods and vehicles (names
    only: nothing is imported to list them).
    """
    from ..controllers import METHODS
    from ..formations import FORMATIONS
    from ..vehicles import VEHICLES

    formations = ", ".join(FORMATIONS.names())
    p.add_argument("scene", metavar="SCENE",
                   help="a scene file (.toml or .json), the name of a shipped scene (e.g. "
                        f"circle12; list them with `mjcbf scenes`), or a built-in formation "
                        f"({formations})")
    p.add_argument("--agents", type=int, default=None,
                   help="number of agents of the formation (a built-in one or the scene's "
                        "[formation])")
    p.add_argument("--seed", type=int, default=None, help="replaces the scene's seed")
    p.add_argument("--method", default=None,
                   help=f"replaces the scene's method ({', '.join(METHODS.names())})")
    p.add_argument("--set", dest="overrides", action="append", default=[],
                   metavar="KEY=VALUE",
                   help="override a scene key, e.g. params.alpha_vo=10, timestep=0.01 or "
                        f"dynamics=VEHICLE (vehicles: {', '.join(VEHICLES.names())})")


def load_cli_scene(args: argparse.Namespace):
    """The scene named by SCENE (a file, a shipped scene or a built-in
    formation) with the command line's --agents, --set, --seed and --method
    applied."""
    from ..scenefile import load_scene, scene_source

    if args.seed is not None and args.seed < 0:
        raise MjcbfError(f"--seed: must be >= 0, got {args.seed}")
    src, overrides = scene_source(args.scene, args.agents, args.overrides)
    return load_scene(src, overrides=overrides, seed=args.seed, method=args.method)
