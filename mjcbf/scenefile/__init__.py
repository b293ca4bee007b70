"""Scene files: reading TOML/JSON documents, ``--set`` overrides, validation
into :class:`~mjcbf.spec.Scene`, and the scenes mjcbf ships.

* :mod:`~mjcbf.scenefile.overrides`: :func:`read_document`, :func:`apply_overrides`.
* :mod:`~mjcbf.scenefile.parse`: :func:`load_scene` (the schema; agents,
  formations through :mod:`mjcbf.formations`, obstacles through
  :mod:`mjcbf.shapes`, tables through :mod:`mjcbf.tables`), :func:`with_agents`.
* :mod:`~mjcbf.scenefile.checks`: unique names, non-overlapping starts.
* :mod:`~mjcbf.scenefile.library`: :func:`builtin_scene`, the shipped scene
  library (:func:`scene_library_dir`, :func:`find_scene`), scene names of a
  command line (:func:`scene_source`).
"""

from __future__ import annotations

from .library import builtin_scene, find_scene, scene_library_dir, scene_source, shipped_scenes
from .overrides import apply_overrides, read_document
from .parse import load_scene, with_agents

__all__ = ["load_scene", "apply_overrides", "read_document", "builtin_scene", "with_agents",
           "find_scene", "scene_library_dir", "scene_source", "shipped_scenes"]
