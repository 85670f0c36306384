"""Rig configurations for the tests: the shipped study rig, and a tiny rig of a few
hundred spheres that LAMMPS runs in seconds.
"""

from __future__ import annotations

import copy
from pathlib import Path
from typing import Any

import yaml

from pipe_conveyor_monitor.virtual_rig.config import read_rig_document

REPO = Path(__file__).parents[1]
STUDY_RIG = REPO / "config" / "virtual_rig" / "study_rig.yaml"

TINY_RIG: dict[str, Any] = {
    "name": "tiny",
    "tube": {"inner_diameter": 0.08, "belt_thickness": 0.005},
    "material": {
        "density": 1200.0,
        "shear_modulus": 1.98e9,
        "poisson_ratio": 0.28,
        "restitution": 0.5,
        "friction": 0.6,
        "rolling_friction": 0.05,
    },
    "belt": {
        "shear_modulus": 2.67e6,
        "poisson_ratio": 0.47,
        "restitution": 0.45,
        "friction": 0.5,
        "rolling_friction": 0.05,
    },
    "belt_speed": 2.0,
    "column": {"height": 0.08, "packing_fraction": 0.6},
    "mass_flow": 10.0,
    "sizes": {"diameters": [0.008, 0.006], "spread": 0.05},
    "patch": {"angle": 6.283185307179586, "bottom": 0.01, "top": 0.03},
    "time": {"step": 2.0e-4, "settle": 1.0, "belt": 0.5, "steady_from": 0.2, "sample_period": 0.01},
    "stiffness_scaling": {"shear_modulus": 2.0e5},
    "seed": 7,
}


def tiny_rig(**changes: Any) -> dict[str, Any]:
    """A copy of the tiny rig; ``section=value`` replaces a top-level entry."""
    document = copy.deepcopy(TINY_RIG)
    document.update(changes)
    return document


def study_rig() -> dict[str, Any]:
    """The shipped study rig, parsed."""
    document = read_rig_document(STUDY_RIG)
    assert isinstance(document, dict)
    return document


def write_rig(path: Path, document: dict[str, Any]) -> Path:
    """``document`` as YAML at ``path``."""
    path.write_text(yaml.safe_dump(document), encoding="utf-8")
    return path
