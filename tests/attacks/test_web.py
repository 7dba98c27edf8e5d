"""``qlearn serve`` attacked: a real uvicorn process on 127.0.0.1 (requests bounded in
count and time), and the bounds of one request's work in process. Every hostile
request gets a 4xx with JSON that parses, never a 500; the server never blocks its
event loop on a lock, never follows a link out of its models folder, never names its
own paths, and never writes or deletes there."""

from __future__ import annotations

import contextlib
import json
import os
import pickle
import shutil
import socket
import subprocess
import sys
import threading
import time
import zipfile
from collections.abc import Iterator

import httpx
import pytest
from fastapi.testclient import TestClient

from cli_runner import run_cli
from qlearn.apps.tictactoe.training import SHIPPED
from qlearn.web.app import MOST_BODY, create_app
from qlearn.web.sessions import Limits

pytestmark = pytest.mark.timeout(300)


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture(scope="module")
def models(tmp_path_factory):
    """A models folder with one good model and every kind of thing that is not one."""
    outside = tmp_path_factory.mktemp("outside")
    with zipfile.ZipFile(outside / "secret.zip", "w") as z:
        z.writestr("private-member-name.txt", "secret")
    folder = tmp_path_factory.mktemp("models")
    shutil.copy(SHIPPED["x"], folder / "good.npz")
    (folder / "link.npz").symlink_to(outside / "secret.zip")
    (folder / "folder.npz").mkdir()
    os.mkfifo(folder / "fifo.npz")
    (folder / "pickle.npz").write_bytes(pickle.dumps({"q": [1, 2, 3]}))
    (folder / "junk.npz").write_bytes(b"PK\x03\x04 not really a zip")
    stale = folder / f".good.npz.qlearn-{2**22 + 1}.abc.tmp"  # a dead writer's temporary
    stale.write_bytes(b"half a file")
    return folder


@contextlib.contextmanager
def _serving(*options: str) -> Iterator[tuple[str, subprocess.Popen[str]]]:
    """``qlearn serve`` in its own process on a free port, once it answers; its url."""
    port = _free_port()
    p = subprocess.Popen(
        [sys.executable, "-m", "qlearn", "serve", "--port", str(port), *options],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
    )
    url = f"http://127.0.0.1:{port}"
    try:
        for _ in range(400):
            try:
                httpx.get(f"{url}/api/problems", timeout=5)
                break
            except httpx.TransportError:
                time.sleep(0.05)
        yield url, p
    finally:
        if p.poll() is None:
            p.terminate()
        _, err = p.communicate(timeout=20)
        assert "Traceback" not in err, err[-3000:]


@pytest.fixture(scope="module")
def server(models):
    with _serving("--models", str(models)) as (url, _):
        yield url


def _client(url: str) -> httpx.Client:
    return httpx.Client(base_url=url, timeout=60)


def _game_and_run(c: httpx.Client) -> tuple[str, str]:
    game = c.post("/api/games", json={"side": "x"}).json()["id"]
    run = c.post("/api/runs", json={"problem": "frozenlake"}).json()["id"]
    return game, run


HOSTILE = ["NaN", "Infinity", "-Infinity", "1e400", '"\\ud800"', '"\\udfff x"']


@pytest.mark.parametrize("value", HOSTILE)
def test_a_body_json_cannot_carry_back_is_a_422_never_a_500(server, value):
    with _client(server) as c:
        game, run = _game_and_run(c)
        bodies = {
            "/api/games": [f'{{"side": {value}}}', f'{{"side": "x", "seed": {value}}}'],
            "/api/runs": [
                f'{{"problem": "taxi", "alpha": {value}}}',
                f'{{"problem": {value}}}',
                f'{{"problem": "taxi", "gamma": {value}}}',
                f'{{"problem": "dynamaze", "rule": "dyna-q", "planning_steps": {value}}}',
                f'{{"problem": "taxi", "rule": "n-step-sarsa", "n": {value}}}',
                f'{{"problem": "taxi", "rule": "sarsa-lambda", "lam": {value}}}',
                f'{{"problem": "taxi", "rule": "tree-backup", "target_epsilon": {value}}}',
                f'{{"problem": "dynamaze", "rule": "dyna-q-plus", "kappa": {value}}}',
                f'{{"problem": "dynamaze", "rule": "prioritized-sweeping", "theta": {value}}}',
            ],
            f"/api/games/{game}/move": [f'{{"cell": {value}}}'],
            f"/api/runs/{run}/train": [f'{{"episodes": {value}}}'],
        }
        for path, texts in bodies.items():
            for text in texts:
                r = c.post(path, content=text, headers={"content-type": "application/json"})
                assert r.status_code == 422, (path, text, r.status_code, r.text[:300])
                detail = json.loads(r.text)["detail"]  # JSON that parses
                assert detail and all("input" not in d for d in detail)


def test_a_body_over_the_bound_is_a_413_and_never_echoed(server):
    with _client(server) as c:
        big = json.dumps({"side": "x", "model": "m" * (4 * MOST_BODY)})
        r = c.post("/api/games", content=big, headers={"content-type": "application/json"})
        assert r.status_code == 413 and len(r.content) < 1_000
        chunked = (big[i : i + 8192].encode() for i in range(0, len(big), 8192))
        r = c.post("/api/games", content=chunked, headers={"content-type": "application/json"})
        assert r.status_code == 413 and len(r.content) < 1_000
        long_model = json.dumps({"side": "x", "model": "m" * 10_000})  # under the bound
        r = c.post("/api/games", content=long_model, headers={"content-type": "application/json"})
        assert r.status_code == 422 and len(r.content) < 2_000  # named, not echoed


def test_a_session_busy_training_does_not_stall_other_clients(server):
    with _client(server) as busy, _client(server) as other:
        game, _ = _game_and_run(busy)
        run = busy.post("/api/runs", json={"problem": "traffic"}).json()["id"]
        finished: dict[str, float] = {}

        def train():  # 20 million steps: the most one request may ask for
            busy.post(f"/api/runs/{run}/train", json={"episodes": 27_000})
            finished["train"] = time.monotonic()

        def same_session_tab():  # waits for the session's lock: in a worker thread
            busy.get(f"/api/games/{game}")
            finished["tab"] = time.monotonic()

        threads = [threading.Thread(target=train), threading.Thread(target=same_session_tab)]
        for t in threads:
            t.start()
            time.sleep(0.05)
        r = other.get("/api/problems")
        finished["other"] = time.monotonic()
        for t in threads:
            t.join()
        assert r.status_code == 200
        # the other client was answered while the busy session still trained
        assert finished["other"] < finished["train"] <= finished["tab"] + 60


@pytest.mark.parametrize("gamma", [0.9999, 1.0])
def test_planning_past_one_request_s_bound_is_refused(server, gamma):
    with _client(server) as c:
        r = c.post("/api/runs", json={"problem": "traffic", "gamma": gamma})
        assert r.status_code == 400, r.text
        assert "needs more planning than one request may do" in r.json()["detail"]


def test_the_models_folder_lists_only_loadable_models_and_is_never_left(server, models):
    before = sorted(p.name for p in models.iterdir())
    with _client(server) as c:
        assert c.get("/api/models").json()["models"] == ["shipped", "good.npz"]
        for name in ("link.npz", "folder.npz", "fifo.npz", "pickle.npz", "junk.npz", "../x.npz"):
            r = c.post("/api/games", json={"side": "o", "model": name})
            assert r.status_code == 400, (name, r.status_code)
            detail = r.json()["detail"]
            assert "private-member-name" not in detail and str(models) not in detail
            assert "/tmp" not in detail
        assert c.post("/api/games", json={"side": "o", "model": "good.npz"}).status_code == 200
    assert sorted(p.name for p in models.iterdir()) == before  # nothing deleted or added


def test_held_cookie_less_requests_and_foreign_ids(server):
    with _client(server) as c:
        game, _ = _game_and_run(c)
    for _ in range(50):  # each a new session, bounded by the store
        assert httpx.get(f"{server}/api/problems", timeout=30).status_code == 200
    with _client(server) as stranger:
        assert stranger.get(f"/api/games/{game}").status_code == 404  # another session's


def test_a_stream_stops_at_its_bound_and_when_its_client_goes():
    client = TestClient(create_app(limits=Limits(stream_seconds=1.0)))
    run = client.post("/api/runs", json={"problem": "traffic"}).json()["id"]
    with client.stream("GET", f"/api/runs/{run}/stream?episodes=27777&piece=28") as r:
        text = "".join(r.iter_text())
    assert "event: stopped" in text and "one stream works at most 1 s" in text
    events = [line for line in text.splitlines() if line.startswith('data: {"id"')]
    assert 1 <= len(events) < 27777 // 28


def test_sigterm_stops_the_server_while_a_stream_runs():
    with _serving() as (url, p), _client(url) as c:
        run = c.post("/api/runs", json={"problem": "traffic"}).json()["id"]
        with c.stream("GET", f"/api/runs/{run}/stream?episodes=27777&piece=28") as r:
            next(r.iter_lines())  # the stream is working
            p.terminate()
            p.wait(timeout=20)  # it ends, not after the stream's 30 s
    assert p.returncode is not None


def test_many_clients_at_once_get_no_server_error(server):
    """40 clients, 10 requests each, all at once (games, moves, runs, the models):
    every answer a 2xx or a 4xx."""
    statuses: list[int] = []

    def client(i: int) -> None:
        with _client(server) as c:
            game = c.post("/api/games", json={"side": "x", "seed": i})
            statuses.append(game.status_code)
            gid = game.json().get("id")
            for cell in range(4):
                statuses.append(c.post(f"/api/games/{gid}/move", json={"cell": cell}).status_code)
            run = c.post("/api/runs", json={"problem": "factory", "seed": i})
            statuses.append(run.status_code)
            rid = run.json().get("id")
            statuses.append(c.post(f"/api/runs/{rid}/train", json={"episodes": 50}).status_code)
            statuses.append(c.get(f"/api/runs/{rid}").status_code)
            statuses.append(c.get("/api/models").status_code)
            statuses.append(c.get("/api/games/no-such-game").status_code)

    threads = [threading.Thread(target=client, args=(i,)) for i in range(40)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert len(statuses) == 400 and all(s < 500 for s in statuses), sorted(set(statuses))
    assert statuses.count(404) == 40  # only the game that does not exist


def test_cookie_less_requests_leave_at_most_the_store_s_bound():
    """Each cookie-less request that starts a game is a new session with a game: the
    store keeps the most recent ``Limits.sessions``, so memory has a bound whatever
    the count. Here 500 against a bound of 100; benchmarks/bench_serve_attack.py
    measures a real server's memory over 5,000 against the default 1,000."""
    app = create_app(limits=Limits(sessions=100))
    cookies: set[str] = set()
    with TestClient(app) as c:
        for _ in range(500):
            c.cookies.clear()
            r = c.post("/api/games", json={"side": "o"})
            assert r.status_code == 200
            cookies.add(r.cookies["qlearn_session"])
    assert len(cookies) == 500  # each one a session of its own
    assert len(app.state.store) == 100


def test_a_failed_request_without_a_cookie_leaves_no_session():
    """A 404 (an unknown game or run) or a 400 for a cookie-less request: its cookie
    goes with no answer anyone keeps, so the session it made is dropped again."""
    app = create_app()
    with TestClient(app) as c:
        for i in range(200):
            c.cookies.clear()
            assert c.get(f"/api/games/unknown-{i}").status_code == 404
            c.cookies.clear()
            assert c.get(f"/api/runs/unknown-{i}/stream").status_code == 404
            c.cookies.clear()
            bad = c.post("/api/runs", json={"problem": "taxi", "gamma": 0.99999})
            assert bad.status_code == 400
        assert len(app.state.store) == 0
        c.cookies.clear()
        assert c.post("/api/games", json={"side": "x"}).status_code == 200
        assert len(app.state.store) == 1  # a request that works keeps its session


def test_a_stream_sends_whole_states_at_a_bounded_cadence():
    """A traffic run's whole state costs about 1.6 s (its certificate): between whole
    states a stream's events carry the counts and the curve, so its work stays its
    training's; the first and the last event are whole states."""
    client = TestClient(create_app(limits=Limits(stream_seconds=60.0, full_state_seconds=3600)))
    run = client.post("/api/runs", json={"problem": "traffic"}).json()["id"]
    with client.stream("GET", f"/api/runs/{run}/stream?episodes=40&piece=2") as r:
        events = [json.loads(x[5:]) for x in r.iter_lines() if x.startswith('data: {"id"')]
    assert [e["episodes"] for e in events] == list(range(2, 41, 2))
    whole = [i for i, e in enumerate(events) if not e.get("partial")]
    assert whole == [0, len(events) - 1]
    assert all(set(events[i]) == {"id", "partial", "episodes", "steps", "curve", "midway"}
               for i in range(1, len(events) - 1))  # fmt: skip
    assert events[-1]["agreement"] is not None and len(events[-1]["curve"]) == 20


SERVE_OPTIONS = [
    ["--timeout-keep-alive", "0"],
    ["--timeout-keep-alive", "1.5"],
    ["--header-timeout", "nan"],
    ["--header-timeout", "-1"],
    ["--header-timeout", "1e9"],
    ["--limit-concurrency", "0"],
    ["--limit-concurrency", "x"],
]


@pytest.mark.parametrize("options", SERVE_OPTIONS)
def test_a_bad_serve_limit_is_one_line(options):
    r = run_cli("serve", "--port", str(_free_port()), *options)  # refused before it serves
    assert r.returncode == 2 and r.stderr.count("\n") == 1, r.stderr
    assert r.stdout == ""


def test_half_sent_requests_are_let_go_at_the_header_timeout():
    """150 connections (under --limit-concurrency's 200) that send half a request head
    each: the server closes every one after --header-timeout, and a whole request is
    answered throughout."""
    with _serving("--header-timeout", "1") as (url, _):
        port = int(url.rsplit(":", 1)[1])
        held = []
        for _ in range(150):
            s = socket.create_connection(("127.0.0.1", port), timeout=5)
            s.sendall(b"GET /api/problems HTTP/1.1\r\nHost: localhost\r\n")  # no blank line
            held.append(s)
        assert httpx.get(f"{url}/api/models", timeout=10).status_code == 200
        deadline = time.monotonic() + 15
        closed = 0
        for s in held:
            s.settimeout(max(0.1, deadline - time.monotonic()))
            try:
                closed += s.recv(64) == b""
            except OSError:
                pass
            s.close()
        assert closed == 150
        assert httpx.get(f"{url}/api/models", timeout=10).status_code == 200
