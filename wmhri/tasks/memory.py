"""`memory`: the paper's task, but the human's next request is shown for one frame only.

As in `pickplace`, the human points at an object, the robot picks it, and the human then
points at another one (the robot puts the first back) or asks for a handover. But while the
robot puts the object back, the human lowers the arm: on the frame where the robot must pick
the new object, the camera shows only a resting arm (`neutral-empty`). The object to pick
was visible one frame earlier, so a policy that sees only the current frame guesses, and
the exact best memoryless success is 1/3 (tests/test_tasks.py). The human asks for a
handover after a pick with probability 1/4, so an episode holds 3 swaps on average.

| state | shown | right action | reward | next |
| --- | --- | --- | --- | --- |
| pointK-empty | itself | pick K | +1 | handover-holdingK (1/4), pointM-holdingK (3/8 each M != K) |
| pointM-holdingK | itself | put K back | 0 | recallM-empty |
| recallM-empty | neutral-empty | pick M | +1 | as pointM-empty's pick |
| handover-holdingK | itself | hand over | +5, success | ends |

Any other action: -5 and the episode ends.
"""

from __future__ import annotations

from wmhri import task as pickplace
from wmhri.task import N_OBJECTS, NEUTRAL, Outcome, State
from wmhri.tasks import Task

P_HANDOVER = 0.25
CFG = pickplace.TaskConfig(p_handover=P_HANDOVER)
N_PICKPLACE = pickplace.N_STATES
RECALL = tuple(range(N_PICKPLACE, N_PICKPLACE + N_OBJECTS))  # recallM-empty, M = 1..3
NEUTRAL_VIEW = N_PICKPLACE  # the view index of the resting arm, after pickplace's 12

STATE_NAMES = pickplace.STATE_NAMES + tuple(f"recall{m + 1}-empty" for m in range(N_OBJECTS))
VIEWS = pickplace.STATES + (State(NEUTRAL, -1),)
VIEW_OF = tuple(range(N_PICKPLACE)) + (NEUTRAL_VIEW,) * N_OBJECTS


def _as_pickplace(state: int) -> int:
    """recallM-empty acts as pointM-empty (whose index in pickplace is M)."""
    return state - N_PICKPLACE if state in RECALL else state


def outcome(state: int, action: int) -> Outcome:
    """The exact dynamics of one (state, action) pair."""
    out = pickplace.outcome(_as_pickplace(state), action, CFG)
    if out.reward == pickplace.REWARD_PLACE and not out.terminated:
        # put back: the human now wants (next_state's gesture) but has lowered the arm
        (empty,) = out.next_distribution
        return Outcome({RECALL[empty]: 1.0}, out.reward, False, False)
    return out


def optimal_action(state: int) -> int:
    return pickplace.optimal_action(_as_pickplace(state))


TASK = Task(
    name="memory",
    env_id="wmhri/HRIPickPlaceMemory-v0",
    state_names=STATE_NAMES,
    action_names=pickplace.ACTION_NAMES,
    views=VIEWS,
    view_of=VIEW_OF,
    initial=pickplace.INITIAL_STATES,
    outcome=outcome,
    optimal_action=optimal_action,
)
