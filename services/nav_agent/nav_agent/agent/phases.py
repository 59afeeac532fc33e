"""The agent's phases and what each one remembers between steps.

- LOOK_AROUND: the initial full turn (`initial_spin_turns` x turn_left) before any decision;
- RECOVER: a queued manoeuvre after repeated collisions (turn 90 degrees to the freer side,
  then forward twice);
- EXPLORE: toward the chosen frontier, deciding again every k steps or when the goal is
  reached or lost; with no frontier, turning in place (`MAX_IDLE_TURNS`, a full circle),
  then once more with the blacklist cleared, then stopping (`no_frontiers`);
- APPROACH: toward the mapped target, stopping once the stop rule holds;
- STOPPED: STOP was chosen (or is due at the next step after a relaxed stop); final until
  the next episode.

Which phase a step is in follows from this state, in this order: LOOK_AROUND, STOPPED,
RECOVER, then APPROACH when enough target cells are mapped, else EXPLORE.
"""

from __future__ import annotations

import enum

from nav_agent.contracts import MOVE_FORWARD, TURN_LEFT

RECOVERY_TURNS = 3  # a recovery turns 90 degrees (3 x 30) to the freer side ...
RECOVERY_FORWARDS = 2  # ... then moves forward twice
MAX_IDLE_TURNS = 12  # turns without any frontier (a full circle) before giving up


class Phase(enum.Enum):
    LOOK_AROUND = "look_around"
    EXPLORE = "explore"
    APPROACH = "approach"
    RECOVER = "recover"
    STOPPED = "stopped"


class PhaseMachine:
    def __init__(self, initial_spin_turns: int) -> None:
        self.initial_spin_turns = initial_spin_turns
        self.reset()

    def reset(self) -> None:
        self.phase = Phase.LOOK_AROUND if self.initial_spin_turns > 0 else Phase.EXPLORE
        self._spin_left = self.initial_spin_turns
        self._recovery: list[int] = []
        self._stop_due = False
        self._stopped = False
        self._idle_turns = 0

    def at_step_start(self) -> Phase | None:
        """The phase fixed by the remembered state, or None: navigate (explore/approach)."""
        if self._spin_left > 0:
            phase = Phase.LOOK_AROUND
        elif self._stopped or self._stop_due:
            phase = Phase.STOPPED
        elif self._recovery:
            phase = Phase.RECOVER
        else:
            return None
        self.phase = phase
        return phase

    def enter(self, phase: Phase) -> None:
        self.phase = phase

    # ------------------------------------------------------------- look around / recover
    def look_around(self) -> int:
        self._spin_left -= 1
        return TURN_LEFT

    @property
    def recovering(self) -> bool:
        return bool(self._recovery)

    def start_recovery(self, turn: int) -> None:
        self._recovery = [turn] * RECOVERY_TURNS + [MOVE_FORWARD] * RECOVERY_FORWARDS

    def cancel_recovery(self) -> None:
        self._recovery.clear()

    def recovery_action(self) -> int:
        return self._recovery.pop(0)

    # ------------------------------------------------------------- explore without a goal
    def idle_turn(self) -> bool:
        """Turn once more without a frontier? False after a full circle of idle turns."""
        if self._idle_turns < MAX_IDLE_TURNS:
            self._idle_turns += 1
            return True
        return False

    def restart_idle(self) -> None:
        """A frontier was chosen, or the search starts over: a new full circle is allowed."""
        self._idle_turns = 0

    # ------------------------------------------------------------- stop
    def stop_next(self) -> None:
        """Stop at the next step (a relaxed stop before a rejection); no more recovery."""
        self._stop_due = True
        self._recovery.clear()

    def stop(self) -> None:
        self._stopped = True
        self.phase = Phase.STOPPED
