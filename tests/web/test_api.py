"""The page's HTTP API through httpx's TestClient: every route, every error path, the
sessions' bounds, and the two promises (the agent never loses; a streamed run is fit's
table bit for bit)."""

import json
import shutil

import numpy as np
import pytest
from fastapi.testclient import TestClient

import qlearn
import qlearn.agents.registry
from qlearn.agents.tabular import ALGORITHMS
from qlearn.apps.tictactoe import SHIPPED
from qlearn.web.app import create_app
from qlearn.web.sessions import Limits


@pytest.fixture()
def client():
    return TestClient(create_app())


def play_out(client, game, rng):
    while game["status"] == "your-turn":
        free = [i for i, v in enumerate(game["board"]) if v == ""]
        r = client.post(f"/api/games/{game['id']}/move", json={"cell": int(rng.choice(free))})
        assert r.status_code == 200, r.text
        game = r.json()
    return game


@pytest.mark.parametrize("side", ["x", "o"])
def test_the_agent_never_loses_to_random_play(client, side):
    rng = np.random.default_rng(0)
    game = client.post("/api/games", json={"side": side}).json()
    results = []
    for _ in range(60):
        game = play_out(client, game, rng)
        results.append(game["status"])
        game = client.post(f"/api/games/{game['id']}/new").json()
    assert "win" not in results and "loss" in results
    assert game["score"]["wins"] == 0 and sum(game["score"].values()) == 60


def test_a_game_s_board_and_the_agent_s_q(client):
    g = client.post("/api/games", json={"side": "o", "seed": 3}).json()
    assert g["board"].count("X") == 1 and g["status"] == "your-turn"  # X (the agent) opened
    assert len(g["agent_q"]) == 9 and all(v is not None for v in g["agent_q"])
    again = client.get(f"/api/games/{g['id']}").json()
    assert again == g


@pytest.mark.parametrize(
    "method,path,body,status,message",
    [
        ("post", "/api/games", {"side": "z"}, 422, "'x' or 'o'"),
        ("post", "/api/games", {}, 422, "Field required"),
        ("post", "/api/games", {"side": "x", "model": "../../etc/passwd"}, 400, "unknown model"),
        ("post", "/api/games", {"side": "x", "seed": -1}, 422, "greater than or equal"),
        ("get", "/api/games/nope", None, 404, "no game 'nope'"),
        ("post", "/api/games/nope/move", {"cell": 1}, 404, "no game"),
        ("post", "/api/games/nope/new", None, 404, "no game"),
        ("post", "/api/runs", {"problem": "chess"}, 422, "Input should be"),
        ("post", "/api/runs", {"problem": "taxi", "rule": "td"}, 422, "Input should be"),
        ("post", "/api/runs", {"problem": "taxi", "alpha": 0}, 422, "greater than 0"),
        ("post", "/api/runs", {"problem": "taxi", "gamma": 1.5}, 422, "less than or equal"),
        ("get", "/api/runs/nope", None, 404, "no training run"),
        ("post", "/api/runs/nope/train", {"episodes": 5}, 404, "no training run"),
        ("get", "/api/runs/nope/stream", None, 404, "no training run"),
        ("get", "/api/route?start=L1&end=L10", None, 422, "Input should be"),
        ("get", "/api/route?start=L1", None, 422, "Field required"),
        ("get", "/api/taxi/episodes?seed=-3", None, 422, "greater than or equal"),
    ],
)
def test_bad_requests_get_4xx_with_the_reason(client, method, path, body, status, message):
    r = (
        getattr(client, method)(path, json=body)
        if body is not None
        else getattr(client, method)(path)
    )
    assert r.status_code == status, r.text
    assert message in json.dumps(r.json())


def test_moves_a_game_refuses(client):
    g = client.post("/api/games", json={"side": "x"}).json()
    taken = client.post(f"/api/games/{g['id']}/move", json={"cell": 4}).json()
    r = client.post(f"/api/games/{g['id']}/move", json={"cell": 4})
    assert r.status_code == 400 and "cell 4 is taken" in r.json()["detail"]
    assert client.post(f"/api/games/{g['id']}/move", json={"cell": 9}).status_code == 422
    assert client.post(f"/api/games/{g['id']}/move", json={"cell": "a"}).status_code == 422
    over = play_out(client, taken, np.random.default_rng(1))
    r = client.post(f"/api/games/{g['id']}/move", json={"cell": 0})
    assert r.status_code == 400 and f"the game is over ({over['status']})" in r.json()["detail"]


def test_each_browser_sees_only_its_own_games_and_runs():
    app = create_app()
    alice, bob = TestClient(app), TestClient(app)
    g = alice.post("/api/games", json={"side": "x"}).json()
    run = alice.post("/api/runs", json={"problem": "slipgrid"}).json()
    assert bob.get(f"/api/games/{g['id']}").status_code == 404
    assert bob.get(f"/api/runs/{run['id']}").status_code == 404
    assert alice.get(f"/api/games/{g['id']}").status_code == 200
    assert (
        "httponly"
        in alice.post("/api/games", json={"side": "x"})
        .headers.get("set-cookie", "httponly")
        .lower()
    )


def test_sessions_games_and_runs_are_bounded_and_expire():
    app = create_app(limits=Limits(sessions=2, games=2, runs=1, idle_seconds=3600))
    c = TestClient(app)
    ids = [c.post("/api/games", json={"side": "x"}).json()["id"] for _ in range(3)]
    assert c.get(f"/api/games/{ids[0]}").status_code == 404  # the oldest went
    assert all(c.get(f"/api/games/{i}").status_code == 200 for i in ids[1:])
    runs = [c.post("/api/runs", json={"problem": "factory"}).json()["id"] for _ in range(2)]
    assert c.get(f"/api/runs/{runs[0]}").status_code == 404
    others = [TestClient(app) for _ in range(3)]
    for o in others:
        o.post("/api/games", json={"side": "x"})
    assert len(app.state.store) == 2 and c.get(f"/api/games/{ids[2]}").status_code == 404
    quick = create_app(limits=Limits(idle_seconds=0.0))
    q = TestClient(quick)
    gid = q.post("/api/games", json={"side": "x"}).json()["id"]
    assert q.get(f"/api/games/{gid}").status_code == 404  # idle past 0 s: dropped


@pytest.mark.parametrize("rule", ["q", "sarsa", "expected-sarsa", "double-q"])
def test_a_streamed_run_is_fit_s_table_bit_for_bit(client, rule):
    run = client.post(
        "/api/runs", json={"problem": "taxi", "rule": rule, "alpha": 0.2, "gamma": 0.8, "seed": 4}
    ).json()
    client.post(f"/api/runs/{run['id']}/train", json={"episodes": 37})
    with client.stream("GET", f"/api/runs/{run['id']}/stream?episodes=463&piece=100") as s:
        events = [json.loads(line[5:]) for line in s.iter_lines() if line.startswith('data: {"')]
    assert [e["episodes"] for e in events] == [137, 237, 337, 437, 500]
    agent = ALGORITHMS[rule](alpha=0.2, gamma=0.8, epsilon=0.1)
    agent.fit("taxi", episodes=500, seed=4)
    streamed = np.array(events[-1]["q"], dtype=float)
    assert np.array_equal(streamed, agent.q)
    assert events[-1]["greedy"] == agent.policy().tolist()


def test_a_run_s_state_certificate_and_planned_optimum(client):
    run = client.post("/api/runs", json={"problem": "frozenlake", "seed": 1}).json()
    assert run["gap"] is None and run["episodes"] == 0 and run["grid"]["cells"][0] == "SFFF"
    done = client.post(f"/api/runs/{run['id']}/train", json={"episodes": 20_000}).json()
    plan = qlearn.value_iteration(qlearn.from_gymnasium("FrozenLake-v1"), 0.99)
    assert done["planned"] == plan.policy.tolist()
    assert 0 <= done["agreement"] <= 1 and done["gap"] >= -1e-9
    assert len(done["curve"]) == 1 and done["curve"][0][0] == 20_000
    assert set(done["disagreements"]) <= set(range(16))
    assert client.post(f"/api/runs/{run['id']}/train", json={"episodes": 0}).status_code == 422
    problems = client.get("/api/problems").json()
    assert problems["taxi"] == {"alpha": 0.1, "gamma": 0.6, "epsilon": 0.1}


def test_a_dyna_q_run_is_fit_s_and_certifies_its_learned_model(client):
    body = {"problem": "dynamaze", "rule": "dyna-q", "planning_steps": 50, "seed": 3}
    run = client.post("/api/runs", json=body).json()
    assert run["planning_steps"] == 50 and run["model_greedy"] is None and run["updates"] == 0
    done = client.post(f"/api/runs/{run['id']}/train", json={"episodes": 30}).json()
    agent = qlearn.DynaQ(planning_steps=50, alpha=0.1, gamma=0.95, epsilon=0.1)
    agent.fit("dynamaze", episodes=30, seed=3)
    assert np.array_equal(np.array(done["q"], dtype=float), agent.q)
    assert done["model_greedy"] == agent.model_policy().tolist()
    assert done["model_gap"] == 0.0 and done["updates"] == agent.updates
    for bad in ({"planning_steps": -1}, {"planning_steps": 201}, {"planning_steps": 1.5}):
        r = client.post("/api/runs", json={**body, **bad})
        assert r.status_code == 422, bad
    r = client.post("/api/runs", json={"problem": "taxi", "rule": "q", "planning_steps": 5})
    assert r.status_code == 400 and "planning_steps is for dyna-q" in r.json()["detail"]


# Every table learner of the registry on the page, with the options it reads.
PAGE_RUNS = {
    "n-step-sarsa": {"n": 3},
    "tree-backup": {"n": 2, "target_epsilon": 0.2},
    "sarsa-lambda": {"lam": 0.8},
    "watkins-q-lambda": {"lam": 0.5},
    "dyna-q-plus": {"planning_steps": 5, "kappa": 0.001},
    "prioritized-sweeping": {"planning_steps": 5, "theta": 0.0001},
}


def test_the_page_offers_every_table_learner_with_the_options_it_reads(client):
    offered = client.get("/api/learners").json()["learners"]
    tables = qlearn.agents.registry.learners(*qlearn.agents.registry.TABLE_FAMILIES)
    assert [x["name"] for x in offered] == [x.name for x in tables]
    for x in offered:
        assert set(x["options"]) <= set(qlearn.agents.registry.learner(x["name"]).options)
    assert set(PAGE_RUNS) | {"q", "sarsa", "expected-sarsa", "double-q", "dyna-q"} == {
        x["name"] for x in offered
    }


@pytest.mark.parametrize("rule", sorted(PAGE_RUNS))
def test_a_run_of_each_learner_is_fit_s_table_bit_for_bit(client, rule):
    body = {"problem": "frozenlake", "rule": rule, "alpha": 0.2, "gamma": 0.9, "seed": 6}
    run = client.post("/api/runs", json={**body, **PAGE_RUNS[rule]}).json()
    assert all(run[k] == v for k, v in PAGE_RUNS[rule].items())
    client.post(f"/api/runs/{run['id']}/train", json={"episodes": 40})
    done = client.post(f"/api/runs/{run['id']}/train", json={"episodes": 60}).json()
    cls = qlearn.agents.registry.learner(rule).load()
    agent = cls(alpha=0.2, gamma=0.9, epsilon=0.1, **PAGE_RUNS[rule])
    agent.fit("frozenlake", episodes=100, seed=6)
    assert np.array_equal(np.array(done["q"], dtype=float), agent.q)


@pytest.mark.parametrize(
    "body,status,says",
    [
        ({"rule": "q", "n": 3}, 400, "n is for n-step-sarsa, tree-backup, not q"),
        ({"rule": "sarsa-lambda", "n": 3}, 400, "not sarsa-lambda"),
        ({"rule": "dyna-q", "kappa": 0.1}, 400, "kappa is for dyna-q-plus, not dyna-q"),
        ({"rule": "dyna-q-plus", "theta": 0.1}, 400, "theta is for prioritized-sweeping"),
        ({"rule": "n-step-sarsa", "n": 0}, 422, "greater than or equal to 1"),
        ({"rule": "n-step-sarsa", "n": 101}, 422, "less than or equal to 100"),
        ({"rule": "n-step-sarsa", "n": 2.5}, 422, "valid integer"),
        ({"rule": "sarsa-lambda", "lam": 1.5}, 422, "less than or equal to 1"),
        ({"rule": "sarsa-lambda", "lam": "high"}, 422, "valid number"),
        ({"rule": "dyna-q-plus", "kappa": -1}, 422, "greater than or equal to 0"),
        ({"rule": "prioritized-sweeping", "theta": 1e300}, 422, "less than or equal"),
        ({"rule": "linear-sarsa"}, 422, "Input should be"),
        ({"rule": "dqn"}, 422, "Input should be"),
    ],
)
def test_a_learner_s_bad_options_are_refused_in_one_line(client, body, status, says):
    r = client.post("/api/runs", json={"problem": "frozenlake", **body})
    assert r.status_code == status, r.text
    detail = r.json()["detail"]
    text = detail if isinstance(detail, str) else json.dumps(detail)
    assert says in text and "\n" not in text, text


@pytest.mark.parametrize(
    "body",
    [
        {"rule": "sarsa-lambda", "lam": 0.9},
        {"rule": "tree-backup", "n": 50},
        {"rule": "prioritized-sweeping", "planning_steps": 5},
    ],
)
def test_what_one_request_may_train_is_bounded_by_the_learner_s_work(client, body):
    """Traces, n-step returns and the sweeping's queue cost more than a step: one
    request trains at most the problem's bound over that work, the page is told it."""
    q = client.post("/api/runs", json={"problem": "traffic"}).json()
    run = client.post("/api/runs", json={"problem": "traffic", **body}).json()
    most = run["most_episodes"]
    assert 1 <= most < q["most_episodes"] // 10
    r = client.post(f"/api/runs/{run['id']}/train", json={"episodes": most + 1})
    assert r.status_code == 400 and f"at most {most:,}" in r.json()["detail"]
    r = client.get(f"/api/runs/{run['id']}/stream?episodes={most + 1}&piece={most + 1}")
    assert r.status_code == 400 and f"at most {most:,} episodes" in r.json()["detail"]


def test_route_and_taxi(client):
    r = client.get("/api/route?start=L1&end=L9").json()
    assert r["route"] == ["L1", "L2", "L5", "L8", "L9"] and ["L2", "L5"] in r["corridors"]
    t = client.get("/api/taxi/episodes?seed=2").json()
    assert t["trained"]["penalties"] == 0 and t["trained"]["steps"] < 25
    assert t["random"]["steps"] > t["trained"]["steps"]
    assert t["trained"]["frames"][-1]["action"] is None


def test_models_come_only_from_the_served_folder(tmp_path):
    shutil.copy(SHIPPED["x"], tmp_path / "mine.npz")
    (tmp_path / "notes.txt").write_text("not a model")
    c = TestClient(create_app(models=tmp_path))
    assert c.get("/api/models").json() == {"models": ["shipped", "mine.npz"]}
    g = c.post("/api/games", json={"side": "o", "model": "mine.npz"})
    assert g.status_code == 200 and g.json()["model"] == "mine.npz"
    bad = c.post("/api/games", json={"side": "x", "model": "mine.npz"})  # an X model plays X
    assert bad.status_code == 400 and "does not play O" in bad.json()["detail"]
    assert c.post("/api/games", json={"side": "x", "model": "notes.txt"}).status_code == 400


def test_the_page_and_its_files_are_served_with_no_outside_reference(client):
    page = client.get("/")
    assert page.status_code == 200 and 'data-cell="8"' in page.text
    for name in ("app.js", "style.css"):
        r = client.get(f"/static/{name}")
        assert r.status_code == 200
        assert "http://" not in r.text.replace("http://www.w3.org/2000/svg", "")
        assert "https://" not in r.text
    assert "https://" not in page.text and "http://" not in page.text
    assert client.get("/static/../app.py").status_code == 404
    assert client.get("/openapi.json").json()["info"]["title"] == "qlearn"


def test_single_updates_then_a_stream_are_fit_s_table(client):
    run = client.post("/api/runs", json={"problem": "frozenlake", "rule": "q", "seed": 9}).json()
    for _ in range(25):
        state = client.post(f"/api/runs/{run['id']}/step").json()
    u = state["last_update"]
    assert set(u) >= {"s", "a", "r", "s_next", "terminated", "truncated", "action"}
    assert state["steps"] == 25
    done = state["episodes"]
    with client.stream("GET", f"/api/runs/{run['id']}/stream?episodes=2000&piece=1000") as s:
        last = [json.loads(x[5:]) for x in s.iter_lines() if x.startswith('data: {"')][-1]
    settings = {k: state[k] for k in ("alpha", "gamma", "epsilon")}
    agent = ALGORITHMS["q"](**settings)
    agent.fit("FrozenLake-v1", episodes=done + 2000, seed=9)
    assert last["episodes"] == done + 2000 and not last["midway"]
    assert np.array_equal(np.array(last["q"], dtype=float), agent.q) and agent.q.any()
    assert client.post("/api/runs/nope/step").status_code == 404
