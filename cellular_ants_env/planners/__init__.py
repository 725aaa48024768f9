"""Planners as policies: they read the env's state (the map, every robot), not observations.

* ``planner`` (:class:`~cellular_ants_env.planners.prioritized.PlannerPolicy`): centralised
  prioritized planning by space-time A* over the env's own move model, replanning when the
  world leaves the plan. A yardstick, marked centralised in every table.
"""

from cellular_ants_env.planners.prioritized import PlannerPolicy

__all__ = ["PlannerPolicy"]
