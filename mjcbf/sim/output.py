"""Writing a run directory (:mod:`mjcbf.rundir`: whole or not at all, never
over a file mjcbf did not write)."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Callable

import numpy as np

from ..rundir import json_default, json_safe, write_run_dir
from ..spec import Scene
from ..version import __version__
from .loop import RunResult
from .provenance import provenance


def write_run(result: RunResult, scene: Scene, out: str | Path,
              extra_files: dict[str, Callable[[Path], None]] | None = None) -> Path:
    """Write ``metrics.json``, ``trajectory.npz`` and ``scene.json`` into ``out``.

    ``scene.json`` is the scene document with the formation expanded (loading
    it gives the same world) plus a ``[provenance]`` table; non-finite numbers
    in both JSON files are the strings ``"inf"``, ``"-inf"``, ``"nan"``.
    """
    doc = scene.to_document()
    doc["provenance"] = provenance()

    def dump(obj) -> str:
        return json.dumps(json_safe(obj), indent=2, default=json_default, allow_nan=False) + "\n"

    files: dict[str, Callable[[Path], None]] = {
        "metrics.json": lambda p: p.write_text(dump(result.metrics)),
        "trajectory.npz": lambda p: np.savez_compressed(p, **result.trajectory),
        "scene.json": lambda p: p.write_text(dump(doc)),
    }
    files.update(extra_files or {})
    return write_run_dir(out, files, version=__version__,
                         meta={"scene_source": scene_source(scene)})


def scene_source(scene: Scene) -> str:
    """The scene's file as an absolute path (else its ``source`` text): what
    tells two runs of different scene files with the same name apart."""
    src = Path(scene.source)
    return str(src.resolve()) if src.is_file() else str(scene.source)
