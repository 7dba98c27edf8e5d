"""``qlearn serve``'s application: the HTTP API under /api (OpenAPI docs at /docs) and the
page, HTML, CSS and JavaScript served from the package itself (no build step, no CDN).

Every request body and parameter is validated by pydantic (a bad one is a 422 with
the reason); a user's mistake the library catches (a taken square, an unknown model)
is a 400 with its one-line message; no request reaches a 500 on purpose. A browser is
a session (a cookie); its games and runs are its own (``sessions.py``).
"""

from __future__ import annotations

import json
from collections.abc import Iterator
from pathlib import Path
from typing import Annotated, Any, Literal

from fastapi import Depends, FastAPI, HTTPException, Query, Request, Response
from fastapi.responses import FileResponse, JSONResponse, StreamingResponse
from fastapi.staticfiles import StaticFiles
from pydantic import BaseModel, ConfigDict, Field

from qlearn.apps.factory import LOCATIONS, optimal_route
from qlearn.apps.tictactoe.game import X
from qlearn.errors import UserError
from qlearn.web import taxi
from qlearn.web.games import Game, Models, new_game
from qlearn.web.sessions import Limits, Session, SessionStore
from qlearn.web.training import PROBLEMS, Run, defaults, most_episodes, start_run

STATIC = Path(__file__).parent / "static"
COOKIE = "qlearn_session"
Rule = Literal["q", "sarsa", "expected-sarsa", "double-q"]
Problem = Literal["factory", "slipgrid", "frozenlake", "cliffwalking", "taxi", "traffic"]
Location = Literal["L1", "L2", "L3", "L4", "L5", "L6", "L7", "L8", "L9"]


class Body(BaseModel):
    """A request body: types as the schema says them (no "1" for 1, no false for 0)."""

    model_config = ConfigDict(strict=True, extra="forbid")


class Problem400(BaseModel):
    detail: str = Field(description="what was wrong, in one line")


ERRORS: dict[int | str, dict[str, Any]] = {
    400: {"model": Problem400, "description": "a request the library refuses, with the reason"},
    404: {"model": Problem400, "description": "no such game or run in this session"},
}
MOST_EVENTS = 1_000  # events one stream may send


class NewGame(Body):
    side: Literal["x", "o"] = Field(description="the person's side: X moves first")
    model: str = Field(
        "shipped", max_length=200, description="'shipped' or a name /api/models lists"
    )
    seed: int = Field(0, ge=0, le=2**32 - 1, description="the agent's tie-breaks")


class Move(Body):
    cell: int = Field(ge=0, le=8, description="0..8, row by row")


class NewRun(Body):
    problem: Problem
    rule: Rule = "q"
    alpha: float | None = Field(None, gt=0, le=1)
    gamma: float | None = Field(None, ge=0, le=1)
    epsilon: float | None = Field(None, ge=0, le=1)
    seed: int = Field(0, ge=0, le=2**32 - 1)


class Episodes(Body):
    episodes: int = Field(ge=1, le=1_000_000, description="training episodes to run now")


def _game_state(gid: str, g: Game) -> dict[str, Any]:
    return {
        "id": gid,
        "side": "x" if g.human == X else "o",
        "board": ["" if v == 0 else "XO"[v - 1] for v in g.board],
        "status": g.status(),
        "score": dict(g.score),
        "model": g.model,
        "agent_q": g.last_q,
    }


async def session(request: Request, response: Response) -> Session:
    """The browser's session (made, and its cookie set, on its first request)."""
    store: SessionStore = request.app.state.store
    sid, s = store.get_or_create(request.cookies.get(COOKIE))
    if request.cookies.get(COOKIE) != sid:
        response.set_cookie(COOKIE, sid, httponly=True, samesite="strict")
    return s


Sess = Annotated[Session, Depends(session)]


def create_app(*, models: Path | None = None, limits: Limits | None = None) -> FastAPI:
    """The application; ``models`` is the folder of extra tic-tac-toe models.

    Example:
        >>> app = create_app()
        >>> sorted(r.path for r in app.routes if r.path.startswith("/api/games"))[:2]
        ['/api/games', '/api/games/{game_id}']
    """
    limits = limits or Limits()
    store = SessionStore(limits)
    known = Models(models)
    app = FastAPI(
        title="qlearn",
        description="Play tic-tac-toe against the agent, watch Q-learning learn, look "
        "inside the table.",
        version="1",
    )
    app.state.store = store
    app.mount("/static", StaticFiles(directory=STATIC), name="static")

    @app.exception_handler(UserError)
    async def user_error(request: Request, exc: UserError) -> JSONResponse:
        return JSONResponse({"detail": str(exc)}, status_code=400)

    def game_of(s: Session, game_id: str) -> Game:
        g = s.games.get(game_id)
        if g is None:
            raise HTTPException(404, f"no game {game_id!r} in this session")
        return g

    def run_of(s: Session, run_id: str) -> Run:
        r = s.runs.get(run_id)
        if r is None:
            raise HTTPException(404, f"no training run {run_id!r} in this session")
        return r

    @app.get("/", include_in_schema=False)
    def page() -> FileResponse:
        return FileResponse(STATIC / "index.html")

    @app.get("/api/models", summary="The tic-tac-toe models a game may use", responses=ERRORS)
    async def list_models() -> dict[str, list[str]]:
        return {"models": known.names()}

    @app.post("/api/games", summary="Start a game against the agent", responses=ERRORS)
    async def create_game(body: NewGame, s: Sess) -> dict[str, Any]:
        with s.lock:
            g = new_game(known, body.side, body.model, body.seed)
            return _game_state(s.games.add(g), g)

    @app.get("/api/games/{game_id}", summary="A game's board, status and score", responses=ERRORS)
    async def get_game(game_id: str, s: Sess) -> dict[str, Any]:
        with s.lock:
            return _game_state(game_id, game_of(s, game_id))

    @app.post(
        "/api/games/{game_id}/move", summary="Mark a square; the agent answers", responses=ERRORS
    )
    async def move(game_id: str, body: Move, s: Sess) -> dict[str, Any]:
        with s.lock:
            g = game_of(s, game_id)
            g.move(body.cell)
            return _game_state(game_id, g)

    @app.post(
        "/api/games/{game_id}/new",
        summary="A new game on the same side, score kept",
        responses=ERRORS,
    )
    async def again(game_id: str, s: Sess) -> dict[str, Any]:
        with s.lock:
            g = game_of(s, game_id)
            g.new_game()
            return _game_state(game_id, g)

    @app.get(
        "/api/problems",
        summary="The problems a run may learn, with their defaults",
        responses=ERRORS,
    )
    async def problems() -> dict[str, Any]:
        return {name: defaults(name) for name in PROBLEMS}

    @app.post("/api/runs", summary="Start a training run", responses=ERRORS)
    def create_run(body: NewRun, s: Sess) -> dict[str, Any]:
        settings = {"alpha": body.alpha, "gamma": body.gamma, "epsilon": body.epsilon}
        with s.lock:
            r = start_run(body.problem, body.rule, settings, body.seed)
            rid = s.runs.add(r)
            return {"id": rid, **r.state()}

    @app.get(
        "/api/runs/{run_id}",
        summary="A run's table, policies, certificate and curve",
        responses=ERRORS,
    )
    def get_run(run_id: str, s: Sess) -> dict[str, Any]:
        with s.lock:
            return {"id": run_id, **run_of(s, run_id).state()}

    @app.post("/api/runs/{run_id}/train", summary="Train some episodes more", responses=ERRORS)
    def train(run_id: str, body: Episodes, s: Sess) -> dict[str, Any]:
        with s.lock:
            r = run_of(s, run_id)
            r.train(body.episodes)
            return {"id": run_id, **r.state()}

    @app.post("/api/runs/{run_id}/step", summary="One TD update", responses=ERRORS)
    def step(run_id: str, s: Sess) -> dict[str, Any]:
        with s.lock:
            r = run_of(s, run_id)
            r.step()
            return {"id": run_id, **r.state()}

    @app.get(
        "/api/runs/{run_id}/stream",
        summary="Train in pieces, each piece's state an event",
        responses=ERRORS,
    )
    def stream(
        run_id: str,
        s: Sess,
        episodes: Annotated[int, Query(ge=1, le=1_000_000)] = 1_000,
        piece: Annotated[int, Query(ge=1, le=1_000_000)] = 100,
    ) -> StreamingResponse:
        r = run_of(s, run_id)
        if episodes > MOST_EVENTS * piece:
            raise UserError(
                f"{episodes:,} episodes in pieces of {piece:,} are more than {MOST_EVENTS:,} "
                "events: ask for bigger pieces"
            )
        if episodes > most_episodes(r.name):
            raise UserError(f"at most {most_episodes(r.name):,} episodes of {r.name} a request")

        def events() -> Iterator[str]:
            done = 0
            while done < episodes:
                n = min(piece, episodes - done)
                with s.lock:
                    r.train(n)
                    state = r.state()
                done += n
                yield f"data: {json.dumps({'id': run_id, **state})}\n\n"
            yield "event: done\ndata: {}\n\n"

        return StreamingResponse(events(), media_type="text/event-stream")

    @app.get("/api/route", summary="The factory robot's route and its Q-table", responses=ERRORS)
    def route(start: Location, end: Location) -> dict[str, Any]:
        result = optimal_route(start, end)
        corridors = [
            [a, b] for i, a in enumerate(LOCATIONS) for j, b in enumerate(LOCATIONS)
            if i < j and result.moves is not None and result.moves[i, j]
        ]  # fmt: skip
        return {
            "route": result.route,
            "locations": list(result.locations),
            "corridors": corridors,
            "q": result.q.tolist(),
        }

    @app.get(
        "/api/taxi/episodes",
        summary="A trained and a random Taxi agent, one episode each",
        responses=ERRORS,
    )
    def taxi_episodes(seed: Annotated[int, Query(ge=0, le=2**32 - 1)] = 0) -> dict[str, Any]:
        return taxi.episodes(seed)

    return app
