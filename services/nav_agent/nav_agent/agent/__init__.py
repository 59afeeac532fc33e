"""The HRO navigation agent (`HROAgent`) and its collaborators, one module each:

- `hro_agent`: the orchestrator (`act` = perceive, update the map, let the phase decide);
- `phases`: the phase machine (look around, explore, approach, recover, stopped);
- `goals`: the current goal and its per-goal counts (progress, stall, collisions);
- `collisions`: collision detection, recovery or giving the goal up;
- `frontier_memory`: blacklisted frontiers and rejected target cells.

The planner (`planning.goal_planner`), the stop rule (`planning.stop_rule`), the map
(`mapping`) and the frontier policies (`policies`) live in their own packages.
"""

from nav_agent.agent.goals import Goal
from nav_agent.agent.hro_agent import HROAgent
from nav_agent.agent.phases import Phase

__all__ = ["Goal", "HROAgent", "Phase"]
