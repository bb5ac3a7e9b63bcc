"""The package's layers: the analysis and the capillary laws read the solver's outputs, never the solver
protocol itself, so that an analysis of a finished study does not depend on how its runs were driven."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parents[1] / "src" / "ftmodes"


def _imports(path: Path) -> set[str]:
    """Modules a file imports, at its top or inside a function (a lazy import is an arrow all the same)."""
    names = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            names |= {alias.name for alias in node.names}
        elif isinstance(node, ast.ImportFrom) and node.module:
            names.add(node.module)
    return names


@pytest.mark.parametrize("layer", ["analysis", "capillary"])
def test_lower_layers_do_not_import_the_protocol(layer):
    offenders = {f"{path.relative_to(SRC)}: {name}" for path in sorted((SRC / layer).glob("*.py"))
                 for name in _imports(path) if name.startswith("ftmodes.protocol")}
    assert not offenders, f"the {layer} layer imports the solver protocol: {sorted(offenders)}"


def test_the_material_constants_have_one_home():
    from ftmodes import materials
    from ftmodes.protocol import numerics
    assert numerics.effective_youngs_modulus is materials.effective_youngs_modulus
    # eq 5, two bodies of one material: E* = E / (2 (1 - nu^2)); G = E / (2 (1 + nu))
    assert materials.effective_youngs_modulus(7.0e10, 0.25) == pytest.approx(3.7333333e10, rel=1e-7)
    assert materials.shear_modulus(7.0e10, 0.25) == pytest.approx(2.8e10, rel=1e-12)
