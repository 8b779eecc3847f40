"""The paper's experiments (Sec. 4): scenarios, figures, tables, robustness studies, reports."""

from .experiment import (CONTROLLERS, PLANTS, Disturbance, Experiment, Run, arm_models, preset_plant_config,
                         run_experiment)
from .paper import EXPERIMENTS, PAPER, Plan, reproduce_scenarios, scenarios
from .reproduce import execute, reproduce, run_one

__all__ = ["CONTROLLERS", "Disturbance", "EXPERIMENTS", "PAPER", "PLANTS", "Plan", "Run", "Experiment",
           "arm_models", "execute", "preset_plant_config", "reproduce", "reproduce_scenarios", "run_one", "run_experiment",
           "scenarios"]
