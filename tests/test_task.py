import numpy as np
import pytest

from wmhri.task import (
    HANDOVER,
    INITIAL_STATES,
    N_ACTIONS,
    N_STATES,
    STATE_INDEX,
    STATE_NAMES,
    State,
    TaskConfig,
    optimal_action,
    outcome,
    transition_table,
)

CFG = TaskConfig()


def test_twelve_named_states():
    assert N_STATES == 12
    assert STATE_NAMES[:3] == ("point1-empty", "point2-empty", "point3-empty")
    assert "point2-holding1" in STATE_NAMES and "handover-holding3" in STATE_NAMES
    assert "point1-holding1" not in STATE_NAMES
    assert len(set(STATE_NAMES)) == 12


def _expected(state: State, action: int):
    """The spec's table, written out independently of `outcome`."""
    if state.held < 0:
        if action == state.gesture:
            return (
                1.0,
                False,
                {f"handover-holding{action + 1}": 1 / 3}
                | {f"point{m + 1}-holding{action + 1}": 1 / 3 for m in range(3) if m != action},
            )
        return -5.0, True, {}
    if state.gesture == HANDOVER:
        return (5.0, True, {}) if action == HANDOVER else (-5.0, True, {})
    if action == state.held:
        return 0.0, False, {f"point{state.gesture + 1}-empty": 1.0}
    return -5.0, True, {}


@pytest.mark.parametrize("s", range(12))
@pytest.mark.parametrize("a", range(N_ACTIONS))
def test_every_state_action_pair(s, a):
    reward, terminated, dist = _expected(State(*_unpack(s)), a)
    out = outcome(s, a, CFG)
    assert out.reward == reward and out.terminated == terminated
    got = {STATE_NAMES[k]: p for k, p in out.next_distribution.items()}
    assert got.keys() == dist.keys()
    assert all(got[k] == pytest.approx(dist[k]) for k in dist)
    assert out.success == (reward == 5.0)


def _unpack(s: int):
    st = [k for k, v in STATE_INDEX.items() if v == s][0]
    return st.gesture, st.held


def test_p_handover_shapes_the_pick_outcome():
    out = outcome(STATE_INDEX[State(0, -1)], 0, TaskConfig(p_handover=0.5))
    assert out.next_distribution[STATE_INDEX[State(HANDOVER, 0)]] == 0.5
    assert out.next_distribution[STATE_INDEX[State(1, 0)]] == 0.25


def test_transition_rows_sum_to_one_or_zero():
    table = transition_table(CFG)
    sums = table.sum(axis=2)
    assert np.all((np.isclose(sums, 1)) | (sums == 0))
    assert np.count_nonzero(sums) == 9  # 3 picks + 6 put-backs continue the episode


def test_initial_states_are_the_empty_handed_points():
    assert [STATE_NAMES[s] for s in INITIAL_STATES] == [
        "point1-empty",
        "point2-empty",
        "point3-empty",
    ]


def test_optimal_action_is_never_wrong():
    for s in range(12):
        assert outcome(s, optimal_action(s), CFG).reward >= 0
