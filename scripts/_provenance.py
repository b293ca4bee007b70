"""Shared by the result scripts: which code produced a results file."""

from __future__ import annotations

from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def code_version() -> str:
    """HEAD commit and the mjcbf files that differed from it when the run started."""
    import subprocess

    try:
        head = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=ROOT, text=True,
                              capture_output=True, check=True).stdout.strip()
        dirty = subprocess.run(["git", "status", "--porcelain", "--", "mjcbf", "models"],
                               cwd=ROOT, text=True, capture_output=True).stdout.split("\n")
        files = [line[3:] for line in dirty if line.strip()]
    except (OSError, subprocess.CalledProcessError):
        return "unknown (not a git checkout)"
    return f"commit {head}" + (f", with uncommitted changes in {', '.join(files)}"
                               if files else "")


def cpu_model() -> str:
    """The CPU's model name: jammed scenes' outcomes (which seed fails, how many
    QPs) move with a machine's rounding, so a results file says where it ran
    (:func:`mjcbf.numerics.cpu_model`)."""
    try:
        from mjcbf.numerics import cpu_model as model
    except ImportError:   # (an older package, as digests.py may run against)
        import platform

        return platform.processor() or platform.machine() or "unknown"
    return model()
