"""A planar double integrator whose body is drawn as a square plate around its
collision sphere: one module plus one MJCF file (``toy_square.xml``, found
beside this module)."""

from __future__ import annotations

from mjcbf.vehicles.double_integrator import DoubleIntegrator


class ToySquare(DoubleIntegrator):
    name = "toy_square"
    model_file = "toy_square.xml"
