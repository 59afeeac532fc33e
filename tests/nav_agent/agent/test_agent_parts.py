"""The agent's collaborators on their own: the phase machine's order, the goal tracker's
per-goal counts, the frontier memory and the collision monitor's verdicts."""

from __future__ import annotations

import numpy as np

from nav_agent.agent import Goal, Phase
from nav_agent.agent.collisions import CollisionMonitor
from nav_agent.agent.frontier_memory import FrontierMemory
from nav_agent.agent.goals import GoalTracker
from nav_agent.agent.phases import MAX_IDLE_TURNS, PhaseMachine
from nav_agent.config import PlannerConfig
from nav_agent.contracts import MOVE_FORWARD, TURN_LEFT, TURN_RIGHT
from nav_agent.frontiers import Frontier
from nav_agent.mapping import AgentPose

CELL_M = 0.05


def test_phase_order_look_around_then_stop_then_recover_then_navigate():
    phases = PhaseMachine(initial_spin_turns=2)
    assert phases.phase is Phase.LOOK_AROUND
    phases.start_recovery(TURN_RIGHT)
    assert [phases.at_step_start(), phases.look_around()] == [Phase.LOOK_AROUND, TURN_LEFT]
    phases.look_around()
    assert phases.at_step_start() is Phase.RECOVER  # the look around came first
    assert [phases.recovery_action() for _ in range(5)] == [TURN_RIGHT] * 3 + [MOVE_FORWARD] * 2
    assert phases.at_step_start() is None  # navigate: explore or approach
    phases.start_recovery(TURN_LEFT)
    phases.stop_next()  # a relaxed stop cancels the recovery and wins
    assert phases.at_step_start() is Phase.STOPPED and not phases.recovering
    phases.reset()
    assert phases.at_step_start() is Phase.LOOK_AROUND


def test_idle_turns_a_full_circle_then_gives_up_until_restarted():
    phases = PhaseMachine(initial_spin_turns=0)
    assert all(phases.idle_turn() for _ in range(MAX_IDLE_TURNS))
    assert not phases.idle_turn()
    phases.restart_idle()
    assert phases.idle_turn()


def _goal(kind, point):
    return Goal(kind, point, np.array([point]))


def test_goal_counts_survive_a_re_decision_of_the_same_goal_only():
    cfg = PlannerConfig(no_progress_steps=3, progress_epsilon_m=0.1, target_give_up_steps=2)
    goals = GoalTracker(cfg, CELL_M)
    goals.set(_goal("frontier", (100, 100)))
    assert not goals.no_progress(5.0)  # first distance: progress
    assert not goals.no_progress(4.95) and not goals.no_progress(5.0)  # within epsilon
    goals.collisions = 2
    goals.set(_goal("frontier", (110, 100)))  # 0.5 m away: the same goal, counts kept
    assert goals.collisions == 2 and goals.no_progress(4.99)  # third step without progress
    goals.set(_goal("frontier", (140, 100)))  # 2 m away: a new goal
    assert goals.collisions == 0 and goals.steps_without_progress == 0
    goals.set(_goal("target", (140, 100)))  # same place, other kind: new
    assert not goals.stalled() and goals.stalled()  # give up at the second stalled step
    assert goals.needs_decision(interval_steps=10)  # a target goal: decide when it vanishes
    goals.set(_goal("frontier", (140, 100)))
    goals.decided()
    assert not goals.needs_decision(10)
    for _ in range(10):
        goals.tick()
    assert goals.needs_decision(10)


def test_aim_at_target_keeps_the_goal_and_updates_its_cells():
    goals = GoalTracker(PlannerConfig(), CELL_M)
    first = np.array([[5, 6], [5, 7]])
    goals.aim_at_target(first)
    goals.stall_steps = 4
    more = np.array([[5, 6], [5, 7], [6, 7]])
    goals.aim_at_target(more)
    assert goals.goal is not None and goals.goal.point == (5, 6)
    assert goals.goal.cells is more and goals.stall_steps == 4


def test_frontier_memory_blacklist_radius_second_chance_and_rejected_cells():
    memory = FrontierMemory(blacklist_radius_cells=10.0)
    near, far = (
        Frontier(np.array([[50, 58]]), (50, 58), 12),
        Frontier(np.array([[50, 61]]), (50, 61), 12),
    )
    memory.forget_frontier((50, 50))
    assert memory.allowed([near, far]) == [far]  # 8 cells away is within the radius
    assert memory.second_chance() and memory.allowed([near, far]) == [near, far]
    memory.forget_frontier((50, 50))
    assert not memory.second_chance()  # once per episode
    memory.reject_target(np.array([[1, 2]]))
    memory.reject_target(np.array([[3, 4]]))
    assert memory.rejected.tolist() == [[1, 2], [3, 4]]
    memory.reset()
    assert memory.rejected.shape == (0, 2) and memory.second_chance() is False


def test_collision_monitor_counts_forward_steps_that_did_not_move():
    cfg = PlannerConfig(
        recovery_after_collisions=2, stuck_after_collisions=4, max_collisions_per_goal=6
    )
    monitor = CollisionMonitor(cfg)
    here, moved = AgentPose(0.0, 0.0, 0.0), AgentPose(0.25, 0.0, 0.0)
    assert not monitor.collided(here, here, TURN_LEFT)  # a turn never collides
    assert not monitor.collided(here, moved, MOVE_FORWARD)
    assert monitor.collided(here, here, MOVE_FORWARD)
    assert monitor.verdict(goal_collisions=1, recovering=False) is None
    assert monitor.collided(here, here, MOVE_FORWARD)
    assert monitor.verdict(goal_collisions=2, recovering=False) == "recover"
    assert monitor.verdict(goal_collisions=2, recovering=True) is None  # already recovering
    for _ in range(2):
        monitor.collided(here, here, MOVE_FORWARD)
    assert monitor.verdict(goal_collisions=4, recovering=True) == "give_up"
    assert monitor.stuck and monitor.stuck_events == 1 and monitor.consecutive == 0
    assert monitor.collided(here, here, MOVE_FORWARD)
    assert monitor.verdict(goal_collisions=6, recovering=False) == "give_up"  # per goal
    assert monitor.collisions == 5
