"""A scene's MJCF text, composed once per process.

Composing a scene in PyMJCF costs about 5-15 ms per agent (a parse of the
vehicle's model file, then the attach and the XML writer): most of building
a :class:`mjcbf.world.World`, whose compile from the text takes a few
milliseconds. Worlds of the same scene (a test suite, repeated runs, an
environment's resets) take the text from here: :func:`scene_xml` keys it on
everything :func:`mjcbf.world.build_mjcf` reads (the scene's name, time step,
agents and obstacles, each agent's resolved parameters, the off-screen
buffer, and the registered vehicle and shape classes), so an equal key gives
the same text. Model files under ``models/`` are read when a key is first
composed: an edit of one is seen by scenes composed after it.
"""

from __future__ import annotations

from collections import OrderedDict
from collections.abc import Callable, Sequence

from .params import Params
from .shapes import SHAPES
from .spec import Scene
from .vehicles import get_vehicle

MAX_ENTRIES = 16
"""Scenes kept (least recently used dropped first)."""
MAX_CHARS = 50_000_000
"""Total XML kept, in characters (a 10 000-agent scene is about 10 MB)."""

_CACHE: OrderedDict[tuple, tuple[str, dict[str, bytes]]] = OrderedDict()


def key(scene: Scene, offscreen: tuple[int, int], params: Sequence[Params]) -> tuple:
    """What the composed XML of ``scene`` depends on (hashable)."""
    kinds = tuple(sorted((d, get_vehicle(d)) for d in {a.dynamics for a in scene.agents}))
    shapes = tuple((o.shape, SHAPES.get(o.shape)) for o in scene.obstacles)
    return (scene.name, scene.timestep, scene.agents, scene.obstacles, tuple(params),
            tuple(int(x) for x in offscreen), kinds, shapes)


def scene_xml(scene: Scene, offscreen: tuple[int, int], params: Sequence[Params],
              compose: Callable[[], object]) -> tuple[str, dict[str, bytes]]:
    """The MJCF text and assets of ``scene``: from the cache, or from
    ``compose()`` (a PyMJCF root: :func:`mjcbf.world.build_mjcf` of the same
    arguments), kept for the next world of the same key."""
    k: tuple | None = key(scene, offscreen, params)
    try:
        hit = _CACHE.get(k)
    except TypeError:   # (an unhashable value in a plug-in's parameters: not kept)
        k, hit = None, None
    if hit is not None:
        _CACHE.move_to_end(k)
        return hit[0], dict(hit[1])
    root = compose()
    xml, assets = root.to_xml_string(), root.get_assets()
    if k is not None:
        _CACHE[k] = (xml, dict(assets))
        while len(_CACHE) > MAX_ENTRIES or (len(_CACHE) > 1 and _chars() > MAX_CHARS):
            _CACHE.popitem(last=False)
    return xml, assets


def _chars() -> int:
    return sum(len(x) for x, _ in _CACHE.values())


def clear() -> None:
    """Forget every composed scene."""
    _CACHE.clear()
