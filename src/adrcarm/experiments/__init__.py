"""The paper's experiments (Sec. 4): scenarios, figures, tables, robustness studies, reports."""

from .paper import EXPERIMENTS, PAPER, Plan, reproduce_scenarios, scenarios
from .reproduce import execute, reproduce, run_one
from .scenario import CONTROLLERS, PLANTS, Disturbance, Run, Scenario, plant_config, run_scenario

__all__ = ["CONTROLLERS", "Disturbance", "EXPERIMENTS", "PAPER", "PLANTS", "Plan", "Run", "Scenario",
           "execute", "plant_config", "reproduce", "reproduce_scenarios", "run_one", "run_scenario",
           "scenarios"]
