"""Strain maps from OpenSim musculoskeletal models: the built-in shoulder model, patient scaling, tendon
groups, parallel resumable generation, and comparison with reference maps.

The public names are loaded on first use (PEP 562): most of them import OpenSim (about 1.3 s), and the
command line needs only a few light ones (the combine methods) to build its options.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from controller.biomech.compare import MapComparison as MapComparison
    from controller.biomech.compare import compare_sets as compare_sets
    from controller.biomech.evaluator import BUILTIN as BUILTIN
    from controller.biomech.evaluator import CoordinateMap as CoordinateMap
    from controller.biomech.evaluator import ModelSpec as ModelSpec
    from controller.biomech.evaluator import StrainEvaluator as StrainEvaluator
    from controller.biomech.generation import GenerationRequest as GenerationRequest
    from controller.biomech.generation import generate as generate
    from controller.biomech.grid import DEFAULT_AXES as DEFAULT_AXES
    from controller.biomech.grid import parse_activations as parse_activations
    from controller.biomech.grid import parse_axis as parse_axis
    from controller.biomech.model_builtin import BUILTIN_NAME as BUILTIN_NAME
    from controller.biomech.model_builtin import UPPER_ARM_LENGTH_M as UPPER_ARM_LENGTH_M
    from controller.biomech.model_builtin import builtin_model as builtin_model
    from controller.biomech.options import COMBINE_METHODS as COMBINE_METHODS
    from controller.biomech.options import DEFAULT_COMBINE as DEFAULT_COMBINE
    from controller.biomech.options import EQUILIBRIUM_METHODS as EQUILIBRIUM_METHODS
    from controller.biomech.scaling import SCALING_MODES as SCALING_MODES
    from controller.biomech.scaling import scale_model as scale_model
    from controller.biomech.tendon_groups import DEFAULT_GROUPS as DEFAULT_GROUPS
    from controller.biomech.tendon_groups import TendonGroups as TendonGroups


_MODULE_OF = {
    "MapComparison": "compare",
    "compare_sets": "compare",
    "BUILTIN": "evaluator",
    "CoordinateMap": "evaluator",
    "ModelSpec": "evaluator",
    "StrainEvaluator": "evaluator",
    "GenerationRequest": "generation",
    "generate": "generation",
    "DEFAULT_AXES": "grid",
    "parse_activations": "grid",
    "parse_axis": "grid",
    "BUILTIN_NAME": "model_builtin",
    "UPPER_ARM_LENGTH_M": "model_builtin",
    "builtin_model": "model_builtin",
    "SCALING_MODES": "scaling",
    "scale_model": "scaling",
    "COMBINE_METHODS": "options",
    "DEFAULT_COMBINE": "options",
    "EQUILIBRIUM_METHODS": "options",
    "DEFAULT_GROUPS": "tendon_groups",
    "TendonGroups": "tendon_groups",
}
__all__ = list(_MODULE_OF)


def __getattr__(name: str) -> Any:
    if name not in _MODULE_OF:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    return getattr(importlib.import_module(f"{__name__}.{_MODULE_OF[name]}"), name)
