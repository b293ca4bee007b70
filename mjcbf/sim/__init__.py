"""Running a scene: the loop (:mod:`.loop`), MuJoCo contact counting
(:mod:`.contacts`), the recorder, every metric (:mod:`.metrics`),
perturbations and deadlock handling as explicit wrappers, provenance, and
writing the run directory (:mod:`.output`)."""

from __future__ import annotations

from .contacts import ContactMonitor
from .loop import RunResult, StepHook, run
from .output import write_run
from .recorder import Recorder

__all__ = ["ContactMonitor", "Recorder", "RunResult", "StepHook", "run", "write_run"]
