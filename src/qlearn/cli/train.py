"""``qlearn train ENV``: a tabular agent, beside a random agent and the exact optimum."""

from __future__ import annotations

import dataclasses
from typing import Any

import click

from qlearn.agents.config import TabularConfig, TrainResult
from qlearn.agents.dyna import DynaAgent, DynaConfig
from qlearn.agents.linear import LinearAgent, LinearConfig
from qlearn.agents.multistep import MultistepConfig
from qlearn.agents.registry import learners
from qlearn.agents.tabular import TabularAgent, fit_many
from qlearn.console import (
    SectionedCommand,
    config_from,
    config_options,
    distinct_outputs,
    json_option,
    option,
    plot_option,
    positive_int_option,
    print_json,
    report_fields,
    seed_option,
    success_text,
    writable_file,
)
from qlearn.envs.adapters import as_problem, origin
from qlearn.envs.mazes import moving_walls
from qlearn.envs.registry import recommended, recommended_table
from qlearn.errors import UserError
from qlearn.evaluate import EvalReport, Optimality, evaluate
from qlearn.mdp import FiniteMDP
from qlearn.planning import evaluate_policy, value_iteration
from qlearn.plots import learning_curve, learning_curves
from qlearn.plots.policy import cost_to_go_picture, has_policy_picture, policy_picture

PER_ENV = ("alpha", "gamma", "epsilon")
TD_FIELDS = tuple(f.name for f in dataclasses.fields(TabularConfig))
DYNA_FIELDS = tuple(f.name for f in dataclasses.fields(DynaConfig) if f.name not in TD_FIELDS)
MULTI_FIELDS = tuple(f.name for f in dataclasses.fields(MultistepConfig) if f.name not in TD_FIELDS)
LINEAR_FIELDS = tuple(
    f.name for f in dataclasses.fields(LinearConfig) if f.name not in TD_FIELDS + MULTI_FIELDS
)
# The learners trained for episodes (the tables and the linear ones), as the registry
# declares them, and which of them read each option past the TD settings (the rest
# refuse it, naming those that do).
ALGOS = {x.name: x for x in learners() if x.budget == "episodes"}
OPTION_ALGOS: dict[str, tuple[str, ...]] = {}
for _learner in ALGOS.values():
    for _option in _learner.options:
        OPTION_ALGOS[_option] = (*OPTION_ALGOS.get(_option, ()), _learner.name)


@click.command(
    cls=SectionedCommand,
    epilog="\b\nRecommended hyperparameters, used where none are given:\n" + recommended_table(),
)
@click.argument("env")
@option(
    "--algo",
    type=click.Choice(list(ALGOS)),
    default="q",
    show_default=True,
    section="Agent (TabularConfig)",
    help="the TD rule; a Dyna planner (dyna-q, dyna-q-plus, prioritized-sweeping: "
    "Q-learning that learns a model and plans with it); n-step returns (n-step-sarsa, "
    "tree-backup) or traces (sarsa-lambda, watkins-q-lambda); or, for a Box env such "
    "as MountainCar-v0, a linear learner over tile-coded states (linear-sarsa, linear-q)",
)
@config_options(TabularConfig, section="Agent (TabularConfig)", per_env=PER_ENV)
@config_options(
    DynaConfig,
    section="Dyna (DynaConfig: dyna-q, dyna-q-plus, prioritized-sweeping)",
    skip=TD_FIELDS,
    unset=DYNA_FIELDS,
)
@config_options(
    MultistepConfig,
    section="Multi-step (MultistepConfig: n-step-sarsa, tree-backup, sarsa-lambda, "
    "watkins-q-lambda; lam and trace also linear-sarsa, linear-q)",
    skip=TD_FIELDS,
    unset=MULTI_FIELDS,
)
@config_options(
    LinearConfig,
    section="Tile coding (LinearConfig: linear-sarsa, linear-q)",
    skip=TD_FIELDS + MULTI_FIELDS,
    unset=LINEAR_FIELDS,
)
@positive_int_option("--episodes", section="Run", default=100_000, help="training episodes")
@positive_int_option(
    "--eval-episodes", section="Run", default=100, help="episodes to evaluate the trained agent on"
)
@seed_option()
@option(
    "--out",
    type=click.Path(dir_okay=False),
    section="Output",
    help="save the trained agent here (.npz)",
)
@plot_option()
@positive_int_option(
    "--plot-seeds",
    section="Output",
    default=1,
    maximum=1_000,
    help="the --plot curve's seeds: more than 1 draws their mean with a 95% band against "
    "the optimum's return (trained at once; the report is the first seed's)",
)
@option(
    "--plot-policy",
    type=click.Path(dir_okay=False),
    section="Output",
    help="draw the greedy policy to this PNG: on a grid beside the planned one, with "
    "the disagreements framed, and the Q-table; on Taxi, an episode as frames; for a "
    "linear learner on two variables (Mountain Car), the cost-to-go -max_a q",
)
@json_option()
def train(
    env: str,
    algo: str,
    episodes: int,
    eval_episodes: int,
    seed: int,
    out: str | None,
    plot: str | None,
    plot_seeds: int,
    plot_policy: str | None,
    as_json: bool,
    **hyperparameters: Any,
) -> None:
    """Train a tabular agent on ENV (taxi, frozenlake, cliffwalking, slipgrid,
    tictactoe, dynamaze, blockingmaze, shortcutmaze, or a Gymnasium id with Discrete
    spaces) and report how it does, beside a random agent and the exact optimum.
    alpha, gamma and epsilon default to the env's recommended values (below). A Dyna
    agent (--algo dyna-q and the like) also reports its learned model: what it saw,
    and how far the model's optimal policy is from the true optimum.

    alpha and epsilon take a number or a schedule: linear:START:END:EPISODES,
    exponential:START:END:DECAY. For a Deep Q-Network see `qlearn dqn train`."""
    outputs = {"--out": out, "--plot": plot, "--plot-policy": plot_policy}
    saved = ALGOS[algo].file_kind
    for flag, path in outputs.items():
        writable_file(path, flag, model=saved if flag == "--out" else None)
    distinct_outputs(outputs)
    problem = as_problem(env)
    agent = _agent(algo, problem, hyperparameters)
    _check_pictures(problem, env, plot_seeds, plot_policy, agent)
    result = agent.fit(problem, episodes=episodes, seed=seed)
    if out:
        agent.save(out)
    if plot:
        _plot_curves(agent, problem, result, plot, plot_seeds, algo, env, episodes, seed)
    if plot_policy and isinstance(agent, LinearAgent):
        cost_to_go_picture(agent, plot_policy, title=f"{algo} on {env}, seed {seed}")
    elif plot_policy:
        assert isinstance(problem, FiniteMDP)
        plan = value_iteration(problem, agent.config.gamma, progress=False)
        policy_picture(
            problem, agent.q, plan, plot_policy, seed=seed, title=f"{algo} on {env}, seed {seed}"
        )
    report = agent.evaluate(problem, episodes=eval_episodes, seed=seed + 1)
    data = _report_data(agent, problem, result, report, env, algo, eval_episodes, seed)
    files = {"saved": out, "plot": plot, "plot_policy": plot_policy}
    data.update({k: v for k, v in files.items() if v})
    if as_json:
        print_json(data)
        return
    for line in _report_lines(data, result, report.optimality, eval_episodes):
        click.echo(line)


def _check_pictures(
    problem: Any, env: str, plot_seeds: int, plot_policy: str | None, agent: Any
) -> None:
    """The pictures asked for need a model (and, for the policy, a grid or Taxi), or
    for a linear learner's cost-to-go two variables."""
    is_model = isinstance(problem, FiniteMDP)
    if plot_seeds > 1 and not is_model:
        raise UserError("--plot-seeds needs an environment with a model (a P table)")
    if isinstance(agent, LinearAgent) and plot_policy:
        dims = getattr(problem.observation_space, "shape", (0,))
        if dims != (2,):
            raise UserError(
                f"--plot-policy draws a linear learner's cost-to-go over two variables; "
                f"{env}'s observations have {dims[0] if dims else 0}"
            )
        return
    if plot_policy and not (is_model and has_policy_picture(problem)):
        raise UserError(
            f"--plot-policy: {env} has no policy picture (grid worlds and Taxi have one)"
        )


def _agent(algo: str, problem: Any, hyperparameters: dict[str, Any]) -> Any:
    """The agent, alpha, gamma and epsilon not given taken from the env's recommended
    values, else its config's defaults; an option of other algorithms refused."""
    for name, algos in OPTION_ALGOS.items():
        if hyperparameters[name] is not None and algo not in algos:
            flag = "--" + name.replace("_", "-")
            whose = "the Dyna agents " if name in DYNA_FIELDS and len(algos) > 1 else ""
            raise UserError(f"{flag} is for {whose}{', '.join(algos)}, not {algo}")
    cls = ALGOS[algo].config_class
    fallback = {f.name: f.default for f in dataclasses.fields(cls)}
    if cls is not LinearConfig:
        fallback.update(recommended(origin(problem)[0]))
    for name, value in list(hyperparameters.items()):
        if value is None and name in fallback:
            hyperparameters[name] = fallback[name]
    return ALGOS[algo].load()(config_from(cls, hyperparameters))


def _report_data(
    agent: TabularAgent,
    problem: Any,
    result: TrainResult,
    report: EvalReport,
    env: str,
    algo: str,
    eval_episodes: int,
    seed: int,
) -> dict[str, Any]:
    """What ``qlearn train`` reports, as its --json prints it: the training run, the
    trained agent's evaluation, and on a model a random agent's beside it."""
    data: dict[str, Any] = {
        "env": getattr(problem, "env_id", None) or env,
        "algo": algo,
        "episodes": result.episodes,
        "steps": result.steps,
        "train_seconds": result.seconds,
        "steps_per_second": result.steps_per_second,
        **report_fields(report),
    }
    if isinstance(agent, DynaAgent):
        data["learned_model"] = _learned_model_data(agent, report)
    if isinstance(problem, FiniteMDP) or moving_walls(problem) is not None:
        rnd = evaluate(
            "random",
            problem,
            episodes=eval_episodes,
            seed=seed + 2,
            time_limit=False,
            penalty_threshold=agent.config.penalty_threshold,
        )
        data["random"] = rnd.to_dict()
    return data


def _learned_model_data(agent: DynaAgent, report: EvalReport) -> dict[str, Any]:
    """What a Dyna agent learned of its world, as ``--json`` prints it."""
    m = agent.learned
    assert m is not None and agent.tables is not None
    S, A = agent.tables.shape[1:]
    data: dict[str, Any] = {
        "planning_steps": agent.config.planning_steps,
        "updates": agent.updates,
        "states_seen": int(m.counters[0]),
        "states": int(S),
        "pairs_tried": int((m.n_outcomes > 0).sum()),
        "pairs": int(S * A),
    }
    opt = report.model_optimality
    if opt is not None:
        data["optimality"] = opt.to_dict()
    return data


def _report_lines(
    data: dict[str, Any], result: TrainResult, opt: Optimality | None, eval_episodes: int
) -> list[str]:
    """The report as text: the run, the random agent, the trained one, the certificate."""
    ev = data["eval"]
    lines = [
        f"Training finished: {data['env']}, {data['algo']}, {result.episodes:,} episodes, "
        f"{result.steps:,} steps in {result.seconds:.3f} s "
        f"({result.steps_per_second:,.0f} steps/s)"
    ]
    if "random" in data:
        r = data["random"]
        lines.append(
            f"Random agent:  {r['mean_steps']:.1f} timesteps and {r['mean_penalties']:.1f} "
            "penalties per episode"
        )
    lines.append(
        f"Trained agent, {eval_episodes} episodes: {ev['mean_steps']:.2f} timesteps and "
        f"{ev['mean_penalties']:.2f} penalties per episode, {success_text(ev['success_rate'])}"
        f"mean return {ev['mean_return']:.2f}"
    )
    if opt is not None:
        lines.append(
            f"Exact: the greedy policy takes {opt.policy_mean_steps:.2f} steps on average "
            f"(optimum {opt.optimal_mean_steps:.2f}), optimality gap {opt.gap:.4g}, optimal "
            f"action in {opt.agreement:.2%} of {opt.states_checked} states"
        )
    if "learned_model" in data:
        lines.append(_model_line(data["learned_model"]))
    if "saved" in data:
        lines.append(f"Saved to {data['saved']}")
    return lines


def _model_line(m: dict[str, Any]) -> str:
    """A Dyna agent's model in one line: what it saw, and its optimum's certificate."""
    line = (
        f"Learned model: {m['states_seen']:,} of {m['states']:,} states acted from, "
        f"{m['pairs_tried']:,} of {m['pairs']:,} (s, a) tried; {m['updates']:,} updates "
        f"({m['planning_steps']} planned a step)"
    )
    opt = m.get("optimality")
    if opt is not None:
        line += (
            f"; its optimal policy takes {opt['policy_mean_steps']:.2f} steps on the true "
            f"model (optimum {opt['optimal_mean_steps']:.2f}), gap {opt['gap']:.4g}"
        )
    return line


def _plot_curves(
    agent: Any,
    problem: Any,
    result: Any,
    path: str,
    seeds: int,
    algo: str,
    env: str,
    episodes: int,
    seed: int,
) -> None:
    """One seed's learning curve, or ``seeds`` seeds' mean and band against the
    optimum's expected return (value iteration's policy, evaluated exactly)."""
    if seeds == 1:  # (a linear learner's Box env: steps per episode, as the book draws it)
        steps = isinstance(agent, LinearAgent)
        learning_curve(result, path, title=f"{algo} on {env}, seed {seed}", steps=steps)
        return
    runs = [ALGOS[algo].load()(agent.config) for _ in range(seeds)]
    results = fit_many(runs, problem, episodes=episodes, seeds=list(range(seed, seed + seeds)))
    plan = value_iteration(problem, agent.config.gamma, progress=False)
    optimum = evaluate_policy(problem, plan.policy).expected_return
    title = f"{algo} on {env}, seeds {seed}-{seed + seeds - 1}"
    learning_curves(results, path, optimum=optimum, title=title)
