"""The tic-tac-toe agents against minimax: the shipped ones, retrained ones, self-play,
and the same agents on the real PettingZoo game."""

import numpy as np
import pytest

from qlearn import QLearning, TabularAgent, UserError
from qlearn.apps.tictactoe import (
    SHIPPED,
    TicTacToeTraining,
    agent_move,
    game,
    greedy_moves,
    load_model,
    play_pettingzoo,
    sides_of,
    train_tictactoe,
    verify,
)
from qlearn.apps.tictactoe.game import O, X, outcome_probabilities
from qlearn.apps.tictactoe.model import selfplay_mdp
from qlearn.apps.tictactoe.opponents import move_table


@pytest.mark.parametrize("side", ["x", "o"])
def test_shipped_agent_is_perfect(side):
    """Zero flawed moves over every reachable position; 10,000 games against the
    random opponent without a loss; 1,000 against the perfect one, all draws."""
    agent = load_model(side=side)
    assert sides_of(agent) == [side]
    (report,) = verify(agent, games=10_000, perfect_games=1_000, seed=0)
    assert report.positions == (2423 if side == "x" else 2097)
    assert report.flaws == []
    assert report.games["random"]["losses"] == 0
    assert report.games["perfect"] == {"wins": 0, "draws": 1000, "losses": 0}
    # The sampled win rate agrees with the exact one, which is at least the
    # perfect player's (random among its best moves).
    wins = report.games["random"]["wins"] / 10_000
    exact = report.exact["agent"]["win"]
    assert abs(wins - exact) < 4 * np.sqrt(exact * (1 - exact) / 10_000) + 1e-9
    assert report.exact["agent"]["loss"] == 0.0
    assert exact >= report.exact["perfect"]["win"] - 1e-12


@pytest.mark.parametrize("side", ["x", "o"])
def test_training_remakes_the_shipped_tables_bit_for_bit(side):
    agent, result = train_tictactoe(side)
    shipped = load_model(side=side)
    assert np.array_equal(agent.tables, shipped.tables)
    assert result.episodes == TicTacToeTraining().episodes


def test_selfplay_learns_both_sides_to_perfect_play():
    agent, _ = train_tictactoe("x", TicTacToeTraining(opponent="self"))
    assert sides_of(agent) == ["x", "o"]
    reports = verify(agent, games=500, perfect_games=100)
    assert [len(r.flaws) for r in reports] == [0, 0]
    assert [r.games["random"]["losses"] for r in reports] == [0, 0]


def test_flaws_are_found_in_an_untrained_agent():
    """The check can fail: a table of zeros plays its first legal cell everywhere."""
    agent, _ = train_tictactoe("x", TicTacToeTraining(episodes=1, starts="empty"))
    (report,) = verify(agent, games=200, perfect_games=20)
    assert len(report.flaws) > 100
    assert report.games["perfect"]["losses"] > 0


def test_greedy_move_table_matches_exact_game_results():
    agent = load_model(side="o")
    first = greedy_moves(agent, "o", ties="first")
    assert np.allclose(first[~game().over & (game().mover == O)].sum(axis=1), 1.0)
    x_win, _, o_win = outcome_probabilities(move_table(0.0), first)
    assert x_win == 0.0 and o_win == 0.0  # against the perfect X: always a draw


def test_agent_move_breaks_ties_at_random_and_refuses_finished_games():
    agent = load_model(side="x")
    rng = np.random.default_rng(0)
    opening = {agent_move(agent, (0,) * 9, rng) for _ in range(200)}
    best = greedy_moves(agent, "x")[0]
    assert opening == set(np.flatnonzero(best > 0))
    with pytest.raises(UserError, match="over"):
        agent_move(agent, (X, X, X, O, O, 0, 0, 0, 0), rng)


def test_load_refuses_a_model_of_another_game(tmp_path):
    other = QLearning()
    other.fit("FrozenLake-v1", episodes=10, seed=0)
    other.save(tmp_path / "fl.npz")
    with pytest.raises(UserError, match="not a tic-tac-toe model"):
        load_model(tmp_path / "fl.npz")


def test_shipped_files_are_the_core_format():
    for side, path in SHIPPED.items():
        agent = TabularAgent.load(path)
        assert agent.env_id == "qlearn/TicTacToe-v0" and agent.env_kwargs["side"] == side
        assert path.stat().st_size < 100_000  # small


# ------------------------------------------------------------------ PettingZoo
def test_pettingzoo_selfplay_training_equals_the_kernel():
    """Trained on the real PettingZoo env, step by step, the table is the kernel's."""
    from qlearn.apps.tictactoe.pettingzoo_env import PettingZooSelfPlay

    kernel = QLearning(alpha=0.5, gamma=0.9, epsilon=0.3, zero_sum=True)
    kernel.fit(selfplay_mdp(), episodes=1500, seed=3)
    live = QLearning(alpha=0.5, gamma=0.9, epsilon=0.3, zero_sum=True)
    live.fit(PettingZooSelfPlay(), episodes=1500, seed=3)
    assert np.array_equal(kernel.tables, live.tables)
    assert np.count_nonzero(live.tables) > 1000


def test_shipped_agents_on_pettingzoo():
    x, o = load_model(side="x"), load_model(side="o")
    assert play_pettingzoo(x, None, games=150, seed=1)["o_wins"] == 0
    assert play_pettingzoo(None, o, games=150, seed=2)["x_wins"] == 0
    assert play_pettingzoo(x, o, games=30, seed=3) == {"x_wins": 0, "draws": 30, "o_wins": 0}


def test_pettingzoo_board_translation():
    from qlearn.apps.tictactoe.pettingzoo_env import CELL_TO_PZ, board_of, make_pettingzoo

    env = make_pettingzoo()
    env.reset(seed=0)
    env.step(CELL_TO_PZ[1])  # X: row 0, col 1
    env.step(CELL_TO_PZ[5])  # O: row 1, col 2
    obs = env.observe(env.agent_selection)
    assert board_of(obs, env.agent_selection) == (0, X, 0, 0, 0, O, 0, 0, 0)
    # PettingZoo's own numbering: action 3 is the top row's middle cell.
    assert CELL_TO_PZ[1] == 3
