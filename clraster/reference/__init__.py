"""Plain numpy references: a float64 ray caster (the ruler for whole images) and the numpy
twins of every pipeline stage (the ruler for each kernel's buffers)."""
from .raycast import render_reference

__all__ = ["render_reference"]
