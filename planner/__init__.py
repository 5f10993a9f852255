"""The MARS planner: robot and person MDPs over the PMF (paper eqs. 1-5), the belief-sampling person planner and
look-ahead drones, one turn of Algorithm 1, baselines, the oracle and the Monte Carlo evaluator. Pure and
synchronous."""

from planner.config import DRONE_PLANNERS, VARIANTS, PlannerConfig
from planner.coverage import coverage_path
from planner.errors import ConfigError, PlannerError, PlanningError
from planner.guidance import Alert, CellChange, Guidance, GuidanceMemory
from planner.step import Plan, plan_arrays, plan_step

__all__ = [
    "DRONE_PLANNERS", "VARIANTS", "Alert", "CellChange", "ConfigError", "Guidance", "GuidanceMemory", "Plan",
    "PlannerConfig", "PlannerError", "PlanningError", "coverage_path", "plan_arrays", "plan_step",
]
