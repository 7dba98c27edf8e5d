"""The game against known counts and closed forms; the env against its own model."""

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import qlearn
from qlearn import UserError, value_iteration
from qlearn.apps.tictactoe import TicTacToeEnv, game, tictactoe_mdp, winner
from qlearn.apps.tictactoe.game import DRAW, LOSS, WIN, O, X, outcome_probabilities
from qlearn.apps.tictactoe.model import selfplay_mdp
from qlearn.apps.tictactoe.opponents import move_table, parse_opponent


def test_positions_and_endings_match_the_known_counts():
    g = game()
    assert g.n_positions == 5478
    over = g.over
    assert over.sum() == 958
    assert (g.winner[over] == X).sum() == 626
    assert (g.winner[over] == O).sum() == 316
    assert ((g.winner == 0) & over).sum() == 16  # full boards without a line
    assert ((g.mover == X) & ~over).sum() == 2423
    assert ((g.mover == O) & ~over).sum() == 2097


def test_minimax_values():
    g = game()
    assert g.value[0] == DRAW
    assert (g.move_value[0] == DRAW).all()  # every opening draws with best play
    # X holds opposite corners, O the centre, O to move: a corner lets X fork,
    # an edge holds the draw (the classic trap).
    s = g.position((X, 0, 0, 0, O, 0, 0, 0, X))
    assert g.value[s] == DRAW
    assert [int(g.move_value[s, c]) for c in (2, 6)] == [LOSS, LOSS]
    assert [int(g.move_value[s, c]) for c in (1, 3, 5, 7)] == [DRAW] * 4
    # X to move completes the top row at 2; nothing else wins.
    s = g.position((X, X, 0, O, O, 0, 0, 0, 0))
    assert g.value[s] == WIN
    assert np.flatnonzero(g.move_value[s] == WIN).tolist() == [2]


def test_minimax_is_consistent_with_the_negamax_recursion():
    g = game()
    for s in np.flatnonzero(~g.over):
        legal = g.child[s] >= 0
        assert g.value[s] == max(-g.value[c] for c in g.child[s, legal])


def test_random_against_random_exact_outcome():
    """The known exact result of two random players: 737/1260, 160/1260, 363/1260."""
    r = move_table(1.0)
    x_win, draw, o_win = outcome_probabilities(r, r)
    assert x_win == pytest.approx(737 / 1260, abs=1e-12)
    assert draw == pytest.approx(160 / 1260, abs=1e-12)
    assert o_win == pytest.approx(363 / 1260, abs=1e-12)


def test_perfect_players_always_draw_and_never_lose_to_random():
    p, r = move_table(0.0), move_table(1.0)
    assert outcome_probabilities(p, p) == pytest.approx((0.0, 1.0, 0.0), abs=1e-12)
    assert outcome_probabilities(p, r)[2] == 0.0
    assert outcome_probabilities(r, p)[0] == 0.0


def test_value_iteration_on_the_mdp_equals_minimax_against_a_perfect_opponent():
    """Against the perfect opponent the optimal value of every position is its
    minimax value (gamma 1: +1 win, 0 draw, -1 loss)."""
    g = game()
    for side in (X, O):
        mdp = tictactoe_mdp("x" if side == X else "o", "perfect", starts="all")
        plan = value_iteration(mdp, gamma=1.0)
        live = mdp.allowed.any(axis=1)
        assert np.allclose(plan.V[live], g.value[live])


@pytest.mark.parametrize(
    "spec,share", [("random", 1.0), ("perfect", 0.0), ("mixed:0.3", 0.3), (0.25, 0.25)]
)
def test_opponent_specs(spec, share):
    assert parse_opponent(spec) == share
    t = move_table(share)
    assert np.allclose(t[~game().over].sum(axis=1), 1.0)


@pytest.mark.parametrize("bad", ["clever", "mixed:x", "mixed:1.5", True])
def test_bad_opponent_specs(bad):
    with pytest.raises(UserError, match="opponent"):
        parse_opponent(bad)


def test_check_env_passes_for_both_sides():
    for side in ("x", "o"):
        env = gym.make("qlearn/TicTacToe-v0", side=side, opponent="mixed:0.5")
        check_env(env.unwrapped)  # with its render modes, as made by gymnasium.make


def test_env_model_is_the_builders_mdp():
    mdp = qlearn.from_gymnasium(TicTacToeEnv(side="o", opponent="random"))
    ref = tictactoe_mdp("o", "random")
    assert np.array_equal(mdp.allowed, ref.allowed)
    assert np.array_equal(mdp.initial, ref.initial)
    live = ref.prob > 0
    assert np.array_equal(mdp.prob, ref.prob)
    assert np.array_equal(mdp.next_state[live], ref.next_state[live])
    assert np.array_equal(mdp.reward[live], ref.reward[live])


def test_env_plays_the_opponent_and_masks_taken_cells():
    env = TicTacToeEnv(side="o", opponent="perfect")
    s, info = env.reset(seed=1)
    board = info["board"]
    assert sum(v == X for v in board) == 1 and sum(v == O for v in board) == 0
    assert list(info["action_mask"]) == [int(v == 0) for v in board]
    taken = board.index(X)
    _, r, terminated, _, _ = env.step(taken)  # marking a taken cell forfeits
    assert terminated and r == -1.0


def test_same_seed_same_rollout():
    def rollout(seed):
        env = TicTacToeEnv(side="x", opponent="random")
        s, info = env.reset(seed=seed)
        rng = np.random.default_rng(seed)
        seen = [s]
        while True:
            a = int(rng.choice(np.flatnonzero(info["action_mask"])))
            s, r, terminated, _, info = env.step(a)
            seen.append(s)
            if terminated:
                return seen, r

    assert rollout(4) == rollout(4)
    assert rollout(4) != rollout(5)  # the seed matters: a control that the check can fail


def test_winner_and_bad_boards():
    assert winner((O, O, O, X, X, 0, X, 0, 0)) == O
    with pytest.raises(UserError, match="cannot arise"):
        game().position((X, X, X, X, 0, 0, 0, 0, 0))
    with pytest.raises(UserError, match="9 cells"):
        game().position((3,) * 9)


def test_selfplay_mdp_rewards_the_mover():
    mdp = selfplay_mdp()
    g = game()
    s = g.position((X, X, 0, O, O, 0, 0, 0, 0))
    assert mdp.reward[s, 2, 0] == 1.0 and mdp.terminated[s, 2, 0]
    assert mdp.reward[s, 5, 0] == 0.0 and not mdp.terminated[s, 5, 0]
