"""Capillary bridge models between two spheres at constant suction.

- ``toroidal``: the paper's toroidal approximation (Wang 2017 eqs 12-13), the reference for the LIGGGHTS port.
- ``young_laplace``: exact axisymmetric Young-Laplace meniscus (shooting), an independent check.
- ``comparison``: toroidal-vs-exact tables (imports pandas; import it explicitly).
- ``exact_table``: the table of the LIGGGHTS model ``capillary/exact`` from ``young_laplace`` (import it explicitly).
"""

from . import toroidal, young_laplace

__all__ = ["toroidal", "young_laplace"]
