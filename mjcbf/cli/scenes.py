"""``mjcbf scenes``: list the shipped scene library and the built-in formations."""

from __future__ import annotations

import argparse

from ..errors import MjcbfError
from .common import Command


def _configure(p: argparse.ArgumentParser) -> None:
    p.add_argument("--paths", action="store_true", help="also print each scene's file")


def listing(paths: bool = False) -> str:
    """The text ``mjcbf scenes`` prints: one line per shipped scene (name and
    description) and per registered formation."""
    from ..formations import FORMATIONS, get_formation
    from ..scenefile import scene_library_dir, shipped_scenes

    scenes = shipped_scenes()
    width = max([len(s.name) for s in scenes] + [len(k) for k in FORMATIONS.names()] + [8])
    lines = [f"Shipped scenes (mjcbf run NAME), in {scene_library_dir()}:"]
    if not scenes:
        lines.append("  (none found)")
    for s in scenes:
        lines.append(f"  {s.name:<{width}}  {s.description}")
        if paths:
            lines.append(f"  {'':<{width}}  {s.path}")
    lines.append("Built-in formations (mjcbf run KIND --agents N, or [formation] kind = KIND):")
    for kind in FORMATIONS.names():
        try:
            text = get_formation(kind).description
        except MjcbfError as exc:  # a plug-in that cannot be imported
            text = f"(cannot be loaded: {exc})"
        lines.append(f"  {kind:<{width}}  {text}")
    return "\n".join(lines)


def _handle(args: argparse.Namespace) -> int:
    print(listing(args.paths))
    return 0


COMMAND = Command(
    help="list the shipped scenes and the built-in formations",
    description="List the scenes shipped with mjcbf (run one with `mjcbf run NAME`) with their "
                "descriptions, and the formations `mjcbf run KIND --agents N` builds.",
    configure=_configure, handler=_handle)
