"""`sequence`: the human shows an order of the three objects, then asks for them in turn.

After the authors' follow-up (a puzzle solved from a human's gestures). The human points at
the three objects one after another, in a random order, lowering the arm for 1 or 2 frames
(at random) after each; then holds out both hands. The robot must wait while it is shown,
then hand the objects over in the order shown. The only reward comes at the end: +5 for the
right order, -5 for a wrong one, for an object given twice, for giving while being shown, or
for waiting when asked. Episodes last 9 to 12 steps. While handing over, the camera shows
the open hands and the object just given (in the gripper): the order itself is visible only
while it is being shown, so a memoryless policy guesses it (tests/test_tasks.py computes the
exact best memoryless success: 1/6).

| state | shown | right action | next |
| --- | --- | --- | --- |
| show ORDER, point i | pointK-empty, K = ORDER[i] | wait | pause i (1 or 2 frames) |
| show ORDER, pause i | neutral-empty | wait | next point; after the third, ask |
| ask ORDER, gave G | handover-empty / -holdingK (K given last) | give ORDER[len G] | gave G+K |
"""

from __future__ import annotations

from itertools import permutations

from wmhri.task import HANDOVER, N_OBJECTS, NEUTRAL, REWARD_HANDOVER, REWARD_WRONG, Outcome, State
from wmhri.tasks import Task

WAIT = 3  # the fourth action; actions 0..2 give object 1..3
ACTION_NAMES = ("give1", "give2", "give3", "wait")
ORDERS = tuple(permutations(range(N_OBJECTS)))

VIEWS = (
    *(State(k, -1) for k in range(N_OBJECTS)),  # pointing at object k
    State(NEUTRAL, -1),  # the arm lowered between two points
    State(HANDOVER, -1),  # asking, nothing given yet
    *(State(HANDOVER, k) for k in range(N_OBJECTS)),  # asking, object k just given
)
NEUTRAL_VIEW, ASK_VIEW = N_OBJECTS, N_OBJECTS + 1


def _key(order: tuple[int, ...]) -> str:
    return "".join(str(k + 1) for k in order)


def _all_states() -> tuple[tuple, ...]:
    """("point", order, i), ("pause", order, i, frames left), ("ask", order, given)."""
    states: list[tuple] = []
    for o in ORDERS:
        for i in range(N_OBJECTS):
            states += [("point", o, i), ("pause", o, i, 1), ("pause", o, i, 2)]
        gave: list[tuple[int, ...]] = [()]
        gave += [(k,) for k in range(N_OBJECTS)]
        gave += [g for g in permutations(range(N_OBJECTS), 2)]
        states += [("ask", o, g) for g in gave]
    return tuple(states)


STATES = _all_states()
INDEX = {s: i for i, s in enumerate(STATES)}


def _name(s: tuple) -> str:
    if s[0] == "point":
        return f"show{_key(s[1])}-point{s[2] + 1}"
    if s[0] == "pause":
        return f"show{_key(s[1])}-pause{s[2] + 1}-{s[3]}"
    return f"ask{_key(s[1])}-gave{_key(s[2]) or 'none'}"


def _view(s: tuple) -> int:
    if s[0] == "point":
        return s[1][s[2]]
    if s[0] == "pause":
        return NEUTRAL_VIEW
    return ASK_VIEW + 1 + s[2][-1] if s[2] else ASK_VIEW


def outcome(state: int, action: int) -> Outcome:
    """The exact dynamics of one (state, action) pair."""
    s = STATES[state]
    wrong = Outcome({}, REWARD_WRONG, True, False)
    if s[0] != "ask":
        if action != WAIT:
            return wrong
        if s[0] == "point":
            o, i = s[1], s[2]
            return Outcome(
                {INDEX[("pause", o, i, 1)]: 0.5, INDEX[("pause", o, i, 2)]: 0.5}, 0.0, False, False
            )
        _, o, i, left = s
        nxt = (
            ("pause", o, i, 1)
            if left == 2
            else ("point", o, i + 1)
            if i + 1 < N_OBJECTS
            else ("ask", o, ())
        )
        return Outcome({INDEX[nxt]: 1.0}, 0.0, False, False)
    _, o, gave = s
    if action == WAIT or action in gave:
        return wrong
    gave = gave + (action,)
    if len(gave) < N_OBJECTS:
        return Outcome({INDEX[("ask", o, gave)]: 1.0}, 0.0, False, False)
    return Outcome({}, REWARD_HANDOVER, True, True) if gave == o else wrong


def optimal_action(state: int) -> int:
    s = STATES[state]
    return s[1][len(s[2])] if s[0] == "ask" else WAIT


TASK = Task(
    name="sequence",
    env_id="wmhri/HRISequence-v0",
    state_names=tuple(_name(s) for s in STATES),
    action_names=ACTION_NAMES,
    views=VIEWS,
    view_of=tuple(_view(s) for s in STATES),
    initial=tuple(INDEX[("point", o, 0)] for o in ORDERS),
    outcome=outcome,
    optimal_action=optimal_action,
)
