"""Imports every module that registers a vehicle, a method, a formation, a
scene table or a CLI subcommand, so that scene files and the CLI see them all.
Add one import line here per new module."""

from . import controllers, vehicles  # noqa: F401
from . import random_scene  # noqa: F401
from . import perturbation  # noqa: F401
from . import deadlock  # noqa: F401,E402  ([deadlock] table)
from . import formations  # noqa: F401,E402  (crossing formation; [record] table)
from .controllers import sampling  # noqa: F401,E402  ([sampling] table)
