"""Planners as policies: they read the env's state (the map, every robot), not observations.

* ``planner`` (:class:`~cellular_ants_env.planners.prioritized.PlannerPolicy`): centralised
  prioritized planning by space-time A* over the env's own move model, replanning when the
  world leaves the plan. A yardstick, marked centralised in every table.
* ``pibt`` (:class:`~cellular_ants_env.planners.pibt.PIBTPolicy`): Priority Inheritance with
  Backtracking, one step at a time, decisions local to each robot and its neighbours (the
  decentralised peer of the CA rules; it knows the static map, as a distance field per nest).
"""

from cellular_ants_env.planners.pibt import PIBTPolicy
from cellular_ants_env.planners.prioritized import PlannerPolicy

__all__ = ["PIBTPolicy", "PlannerPolicy"]
