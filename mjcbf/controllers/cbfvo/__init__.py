"""The CBF-VO controller: orchestration (:mod:`.controller`), configurations
of the method and its variants (:mod:`.config`), candidate pairs
(:mod:`.neighbours`), static obstacles (:mod:`.static`) and the fallback
(:mod:`.fallback`)."""

from __future__ import annotations

from .config import CBF, CBFVO, HVO, HVO_ALL, CbfVoConfig
from .controller import ROW_TOL, CbfVoController
from .step import GroupStep
from .neighbours import brake_radius, default_sensing_radius

__all__ = ["CBF", "CBFVO", "HVO", "HVO_ALL", "CbfVoConfig", "CbfVoController", "GroupStep", "ROW_TOL",
           "brake_radius", "default_sensing_radius"]
