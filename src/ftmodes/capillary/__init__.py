"""Capillary bridge models: toroidal approximation (paper eqs 12-13) and exact Young-Laplace reference."""

from . import toroidal

__all__ = ["toroidal"]
