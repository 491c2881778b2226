"""Scenario files: the schema and the loader."""

from __future__ import annotations

from soarlab.scenario.load import load_scenario, scenario_to_dict, validate_mapping
from soarlab.scenario.schema import Scenario

__all__ = ["Scenario", "load_scenario", "scenario_to_dict", "validate_mapping"]
