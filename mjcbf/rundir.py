"""Run directories and output files: written whole or not at all, and never
at the cost of a file mjcbf did not write.

Rules (``docs/architecture.md``, "Data safety"):

* A run directory carries a marker file, :data:`MARKER`, listing the files
  mjcbf wrote there.
* An existing directory without the marker is refused, unless it is empty.
  The working directory, its ancestors, the home directory and ``/`` are
  always refused.
* A marked run directory is replaced whole only if it holds nothing but the
  files its marker lists; a file a user added there makes the write refuse
  (one line naming it), so it is never removed.
* Files are written into a temporary directory beside the target and moved
  in place only when all are written.
* A single output file (a video, a figure) that already exists is replaced
  only with ``overwrite=True`` (``--overwrite`` on the command line); inside
  a run directory, the marker's rules apply instead.
"""

from __future__ import annotations

import hashlib
import json
import math
import os
import re
import shutil
import tempfile
from pathlib import Path
from typing import Any, Callable, Mapping

import numpy as np

from .errors import MjcbfError

MARKER = ".mjcbf-run"
"""Name of the marker file of a run directory (JSON: ``{"mjcbf": version, "files": [...]}``)."""


# ---------------------------------------------------------------------------
# Names.


def safe_name(text: str) -> str:
    """``text`` as one path component: no separators, no ``..``, no leading dot.

    Characters other than letters, digits, ``.``, ``_``, ``+`` and ``-``
    become ``_``.
    """
    name = re.sub(r"[^A-Za-z0-9._+-]", "_", str(text))
    name = name.replace("..", "_").lstrip(".")
    return name or "run"


def default_run_dir(scene_name: str, method: str, seed: int, *, agents: int | None = None,
                    overrides: tuple[str, ...] | list[str] = (), root: str | Path = "runs"
                    ) -> Path:
    """``runs/<scene>-<method>-s<seed>``, sanitised, saying what the command
    line changed: ``-n<agents>`` for ``--agents``, ``-set<hash>`` for ``--set``
    assignments (so different runs never share a directory)."""
    name = f"{scene_name}-{method}-s{seed}"
    if agents is not None:
        name += f"-n{agents}"
    if overrides:
        digest = hashlib.sha256("\n".join(sorted(overrides)).encode()).hexdigest()[:8]
        name += f"-set{digest}"
    return Path(root) / safe_name(name)


# ---------------------------------------------------------------------------
# Checks made before any work.


def protected(path: Path) -> str | None:
    """Why ``path`` may never be a run directory, or ``None``."""
    resolved = path.resolve()
    if resolved == Path(resolved.anchor):
        return "is the file-system root"
    home = Path.home().resolve()
    if resolved == home:
        return "is the home directory"
    cwd = Path.cwd().resolve()
    if resolved == cwd:
        return "is the working directory"
    if resolved in cwd.parents:
        return "is an ancestor of the working directory"
    return None


def _marker(path: str | Path) -> dict[str, Any] | None:
    """The marker document of run directory ``path`` (``None``: no marker;
    ``{}``: one that cannot be read)."""
    marker = Path(path) / MARKER
    if not marker.is_file():
        return None
    try:
        doc = json.loads(marker.read_text())
    except (OSError, ValueError):
        return {}
    return doc if isinstance(doc, dict) else {}


def read_marker(path: Path) -> list[str] | None:
    """Files listed by the marker of run directory ``path`` (``None``: no marker)."""
    doc = _marker(path)
    if doc is None:
        return None
    files = doc.get("files", [])
    return [str(f) for f in files] if isinstance(files, list) else []


def check_run_dir(out: str | Path, flag: str = "--out") -> Path:
    """Fail early (one line naming ``flag``) if writing a run directory at
    ``out`` could lose a file mjcbf did not write, or cannot succeed.

    Returns:
        ``out`` as a :class:`~pathlib.Path`.
    """
    out = Path(out)
    why = protected(out)
    if why is not None:
        raise MjcbfError(f"{flag}: refusing to write a run into {out}: it {why}")
    if out.exists() or out.is_symlink():
        if out.is_symlink() or not out.is_dir():
            raise MjcbfError(f"{flag}: {out} exists and is not a directory")
        listed = read_marker(out)
        present = sorted(p.name for p in out.iterdir())
        if listed is None and present:
            raise MjcbfError(f"{flag}: {out} exists and is not a mjcbf run directory "
                             f"(no {MARKER} marker); choose another path")
        if listed is not None:
            foreign = [p for p in present if p != MARKER and p not in listed]
            if foreign:
                more = f" and {len(foreign) - 3} more" if len(foreign) > 3 else ""
                raise MjcbfError(f"{flag}: {out} holds files mjcbf did not write "
                                 f"({', '.join(foreign[:3])}{more}); move them or choose "
                                 f"another path")
        if os.path.ismount(out):   # (a run directory replaces it: a mount point cannot go)
            raise MjcbfError(f"{flag}: {out} is a mount point; give a directory inside it")
    probe = out.resolve().parent
    while not probe.exists() and not probe.is_symlink():
        probe = probe.parent
    if not probe.is_dir():
        raise MjcbfError(f"{flag}: cannot create {out} ({probe} is not a directory)")
    try:  # a real probe: os.access says yes to root even where mkdir fails (/proc, /sys)
        os.rmdir(tempfile.mkdtemp(prefix=f".{out.name}.", suffix=".probe", dir=probe))
    except OSError as exc:
        raise MjcbfError(f"{flag}: cannot create {out} ({exc.strerror or exc} in {probe})")
    return out


def marker_meta(path: str | Path) -> dict[str, Any]:
    """What the marker of run directory ``path`` records besides its files
    (``{}``: no marker, or none recorded)."""
    meta = (_marker(path) or {}).get("meta")
    return dict(meta) if isinstance(meta, dict) else {}


def read_only(path: Path) -> bool:
    """An existing file that may not be replaced: no write access, or no
    write bit in its mode (checked too: ``os.access`` says yes to root)."""
    return path.exists() and (not os.access(path, os.W_OK) or not path.stat().st_mode & 0o222)


def check_output_file(path: str | Path, flag: str, suffixes: tuple[str, ...],
                      error: type[MjcbfError] = MjcbfError, *, overwrite: bool = False) -> Path:
    """Fail early (before simulating or drawing) if a file cannot be written at
    ``path``: wrong suffix, a directory, a missing or unwritable parent, a
    read-only file in the way, or an existing file without ``overwrite``.
    ``flag`` names the option in the one-line error."""
    p = Path(path)
    if p.suffix.lower() not in suffixes:
        raise error(f"{flag}: must end in {', '.join(suffixes)}, got {str(path)!r}")
    if p.is_dir():
        raise error(f"{flag}: {p} is a directory")
    parent = p.resolve().parent
    if not parent.is_dir():
        raise error(f"{flag}: cannot write {p} (directory {parent} does not exist)")
    try:  # a real probe: os.access says yes to root even on a read-only mount
        fd, probe = tempfile.mkstemp(prefix=f".{p.name}.", suffix=".probe", dir=parent)
        os.close(fd)
        os.unlink(probe)
    except OSError as exc:
        raise error(f"{flag}: cannot write {p} ({exc.strerror or exc} in {parent})")
    if read_only(p):
        raise error(f"{flag}: cannot overwrite {p} (file is read-only)")
    if p.exists() and not overwrite:
        raise error(f"{flag}: {p} exists; pass --overwrite to replace it")
    return p


# ---------------------------------------------------------------------------
# Writing.


def publish(tmp: Path | str, final: Path | str, *, directory: bool = False) -> None:
    """Move a finished temporary file or directory into place with the
    permissions a plain ``open``/``mkdir`` would have given it (``mkstemp`` and
    ``mkdtemp`` create private 0600/0700 entries)."""
    umask = os.umask(0)
    os.umask(umask)
    os.chmod(tmp, (0o777 if directory else 0o666) & ~umask)
    os.replace(tmp, final)


def write_file(path: str | Path, write: Callable[[Path], None]) -> None:
    """Write one file whole or not at all: ``write(tmp)`` fills a temporary
    file beside ``path`` (never a name of the user's), then it is moved in
    place (:func:`publish`); on any error the temporary file goes and
    ``path`` stays as it was."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=path.suffix or ".tmp",
                               dir=path.parent)
    os.close(fd)
    try:
        write(Path(tmp))
        publish(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def json_safe(value: Any) -> Any:
    """``value`` with every non-finite float replaced by the string ``"inf"``,
    ``"-inf"`` or ``"nan"`` (strict JSON has no such numbers)."""
    if isinstance(value, (float, np.floating)):
        value = float(value)
        return value if math.isfinite(value) else str(value)
    if isinstance(value, dict):
        return {k: json_safe(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [json_safe(v) for v in value]
    return value


def json_default(value: Any) -> Any:
    """``json.dumps`` hook for numpy scalars and non-finite floats (as strings)."""
    if isinstance(value, float) and not math.isfinite(value):
        return str(value)
    if isinstance(value, np.generic):
        return value.item()
    if hasattr(value, "to_document"):
        return value.to_document()
    raise TypeError(f"cannot serialise {type(value).__name__}")


def write_run_dir(out: str | Path, files: Mapping[str, Callable[[Path], None]], *,
                  version: str = "", meta: Mapping[str, Any] | None = None) -> Path:
    """Write a run directory whole or not at all.

    Args:
        out: The run directory (checked with :func:`check_run_dir`).
        files: File name -> writer called with the path to write.
        version: mjcbf's version, recorded in the marker.
        meta: JSON-able facts recorded in the marker (:func:`marker_meta`),
            e.g. the scene file the run came from.

    Returns:
        ``out``.
    """
    out = check_run_dir(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{out.name}.", dir=out.parent))
    trash: Path | None = None
    try:
        for name, writer in files.items():
            if Path(name).name != name or name == MARKER:
                raise MjcbfError(f"run file: bad name {name!r}")
            writer(tmp / name)
        doc = {"mjcbf": version, "files": sorted(files)}
        if meta:
            doc["meta"] = dict(meta)
        (tmp / MARKER).write_text(json.dumps(doc) + "\n")
        if out.exists():
            check_run_dir(out)  # again, just before replacing: nothing foreign arrived
            if any(out.iterdir()):
                trash = Path(tempfile.mkdtemp(prefix=f".{out.name}.old.", dir=out.parent))
                os.replace(out, trash / "run")
            else:
                out.rmdir()
        publish(tmp, out, directory=True)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        if trash is not None and (trash / "run").exists() and not out.exists():
            os.replace(trash / "run", out)  # put the previous run back
        raise
    finally:
        if trash is not None:
            # Only the previous run's own files (checked above) are in here.
            shutil.rmtree(trash, ignore_errors=True)
    return out


def read_trajectory(run_dir: str | Path, required: tuple[str, ...],
                    error: type[MjcbfError] = MjcbfError) -> dict[str, np.ndarray]:
    """The arrays of ``RUN_DIR/trajectory.npz``.

    Raises:
        error: One line if ``run_dir`` is not a run directory, the file cannot
            be read, or it lacks one of the ``required`` arrays.
    """
    d = Path(run_dir)
    if not d.is_dir():
        raise error(f"RUN_DIR: {d} is not a directory")
    traj = d / "trajectory.npz"
    if not traj.is_file():
        raise error(f"RUN_DIR: {d} has no trajectory.npz (not a run directory?)")
    try:
        with np.load(traj) as z:
            missing = [k for k in required if k not in z.files]
            if missing:
                raise error(f"RUN_DIR: {traj} lacks {', '.join(missing)}")
            return {k: z[k] for k in z.files}
    except MjcbfError:
        raise
    except Exception as exc:
        raise error(f"RUN_DIR: {traj} cannot be read ({exc.__class__.__name__}: {exc})")


def check_trajectory(arrays: Mapping[str, np.ndarray], where: str | Path,
                     error: type[MjcbfError] = MjcbfError) -> None:
    """Fail (one line naming the array) unless the arrays of a
    ``trajectory.npz`` that are present have the shapes a run writes: ``t``
    (T,), ``pos``/``vel`` (T, N, d) with d 2 or 3, ``qpos`` (T, nq),
    ``contact`` (T, N), ``radius``/``passive`` (N,), ``goal`` (N, d), all
    numeric and ``t``, ``pos``, ``goal``, ``radius`` finite."""
    def arr(key: str) -> np.ndarray:
        a = np.asarray(arrays[key])
        if a.dtype.kind not in "biuf":
            raise error(f"RUN_DIR: {where}: {key} must be numeric, got dtype {a.dtype}")
        return a

    pos = arr("pos")
    if pos.ndim != 3 or pos.shape[2] not in (2, 3) or pos.shape[0] == 0:
        raise error(f"RUN_DIR: {where}: pos must be (T, N, 2) or (T, N, 3), got {pos.shape}")
    T, N, d = pos.shape
    want = {"t": (T,), "pos": (T, N, d), "vel": (T, N, d), "contact": (T, N), "radius": (N,),
            "passive": (N,), "goal": (N, d)}
    for key, shape in want.items():
        if key in arrays and arr(key).shape != shape:
            raise error(f"RUN_DIR: {where}: {key} must have shape {shape} (pos is {pos.shape}), "
                        f"got {arr(key).shape}")
    if "qpos" in arrays and (arr("qpos").ndim != 2 or len(arrays["qpos"]) != T):
        raise error(f"RUN_DIR: {where}: qpos must be (T, nq) with T = {T}, got "
                    f"{np.shape(arrays['qpos'])}")
    for key in ("t", "pos", "goal", "radius"):
        if key in arrays and not np.isfinite(arr(key)).all():
            raise error(f"RUN_DIR: {where}: {key} has non-finite values")
