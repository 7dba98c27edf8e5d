"""The HTTP API under /api, one router per area of the page: the tic-tac-toe games,
the training runs, and the worked examples (the factory's route, Taxi's episodes).

Every request body and parameter is validated by pydantic (a bad one is a 422 with
the reason); a user's mistake the library catches is a 400 (``app.py`` turns every
UserError into one); a missing game or run is a 404.
"""

from __future__ import annotations

import json
import time
from collections.abc import AsyncIterator
from typing import TYPE_CHECKING, Annotated, Any, Literal

from fastapi import APIRouter, Depends, HTTPException, Query, Request, Response
from fastapi.concurrency import run_in_threadpool
from fastapi.responses import StreamingResponse
from pydantic import BaseModel, ConfigDict, Field

from qlearn.apps.factory import LOCATIONS, optimal_route
from qlearn.apps.tictactoe.game import X
from qlearn.errors import UserError
from qlearn.web import taxi
from qlearn.web.games import Game, Models, new_game
from qlearn.web.sessions import Session, SessionStore
from qlearn.web.training import (
    MOST_PLANNING_STEPS,
    OPTIONS,
    PROBLEMS,
    RULES,
    Run,
    defaults,
    page_learners,
    start_run,
)

COOKIE = "qlearn_session"
if TYPE_CHECKING:
    Rule = str
else:  # every table learner of the registry (training.RULES), as the schema's enum
    Rule = Literal[RULES]
Problem = Literal[
    "factory", "slipgrid", "frozenlake", "cliffwalking", "taxi", "traffic", "dynamaze"
]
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
    planning_steps: int | None = Field(
        None, ge=0, le=MOST_PLANNING_STEPS, description="the Dyna learners' planning steps"
    )
    n: int | None = Field(None, ge=1, le=100, description="n-step SARSA's and the tree backup's n")
    lam: float | None = Field(None, ge=0, le=1, description="the traces' lambda")
    target_epsilon: float | None = Field(
        None, ge=0, le=1, description="the tree backup's target policy's epsilon"
    )
    kappa: float | None = Field(None, ge=0, le=1, description="Dyna-Q+'s exploration bonus")
    theta: float | None = Field(
        None, ge=0, le=1e6, description="prioritized sweeping's priority threshold"
    )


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


async def session(request: Request, response: Response) -> AsyncIterator[Session]:
    """The browser's session (made, and its cookie set, on its first request). One
    made for a request that fails (a 404 for an unknown game, a 400) is dropped again:
    its cookie goes with no error response, so nobody could come back to it."""
    store: SessionStore = request.app.state.store
    sid, s = store.get_or_create(request.cookies.get(COOKIE))
    made = request.cookies.get(COOKIE) != sid
    if made:
        response.set_cookie(COOKIE, sid, httponly=True, samesite="strict")
    try:
        yield s
    except Exception:
        if made:
            store.discard(sid)
        raise


Sess = Annotated[Session, Depends(session)]


def game_of(s: Session, game_id: str) -> Game:
    """The session's game ``game_id`` (a 404 where it has none)."""
    g = s.games.get(game_id)
    if g is None:
        raise HTTPException(404, f"no game {game_id!r} in this session")
    return g


def run_of(s: Session, run_id: str) -> Run:
    """The session's training run ``run_id`` (a 404 where it has none)."""
    r = s.runs.get(run_id)
    if r is None:
        raise HTTPException(404, f"no training run {run_id!r} in this session")
    return r


def games_router(known: Models) -> APIRouter:
    """Tic-tac-toe against the agent: the models, a game, its moves."""
    router = APIRouter()

    @router.get("/api/models", summary="The tic-tac-toe models a game may use", responses=ERRORS)
    def list_models() -> dict[str, list[str]]:
        return {"models": known.names()}

    @router.post("/api/games", summary="Start a game against the agent", responses=ERRORS)
    def create_game(body: NewGame, s: Sess) -> dict[str, Any]:
        with s.lock:
            g = new_game(known, body.side, body.model, body.seed)
            return _game_state(s.games.add(g), g)

    @router.get(
        "/api/games/{game_id}", summary="A game's board, status and score", responses=ERRORS
    )
    def get_game(game_id: str, s: Sess) -> dict[str, Any]:
        with s.lock:
            return _game_state(game_id, game_of(s, game_id))

    @router.post(
        "/api/games/{game_id}/move", summary="Mark a square; the agent answers", responses=ERRORS
    )
    def move(game_id: str, body: Move, s: Sess) -> dict[str, Any]:
        with s.lock:
            g = game_of(s, game_id)
            g.move(body.cell)
            return _game_state(game_id, g)

    @router.post(
        "/api/games/{game_id}/new",
        summary="A new game on the same side, score kept",
        responses=ERRORS,
    )
    def again(game_id: str, s: Sess) -> dict[str, Any]:
        with s.lock:
            g = game_of(s, game_id)
            g.new_game()
            return _game_state(game_id, g)

    return router


def runs_router() -> APIRouter:
    """Watching a TD rule learn: the problems, a run, its training a piece at a time."""
    router = APIRouter()

    @router.get(
        "/api/problems",
        summary="The problems a run may learn, with their defaults",
        responses=ERRORS,
    )
    async def problems() -> dict[str, Any]:
        return {name: defaults(name) for name in PROBLEMS}

    @router.get(
        "/api/learners",
        summary="The learners a run may use, each with the options it reads",
        responses=ERRORS,
    )
    async def learners() -> dict[str, Any]:
        return {"learners": page_learners()}

    @router.post("/api/runs", summary="Start a training run", responses=ERRORS)
    def create_run(body: NewRun, s: Sess) -> dict[str, Any]:
        settings = {"alpha": body.alpha, "gamma": body.gamma, "epsilon": body.epsilon}
        settings.update({k: getattr(body, k) for k in OPTIONS if getattr(body, k) is not None})
        with s.lock:
            r = start_run(body.problem, body.rule, settings, body.seed)
            rid = s.runs.add(r)
            return {"id": rid, **r.state()}

    @router.get(
        "/api/runs/{run_id}",
        summary="A run's table, policies, certificate and curve",
        responses=ERRORS,
    )
    def get_run(run_id: str, s: Sess) -> dict[str, Any]:
        with s.lock:
            return {"id": run_id, **run_of(s, run_id).state()}

    @router.post("/api/runs/{run_id}/train", summary="Train some episodes more", responses=ERRORS)
    def train(run_id: str, body: Episodes, s: Sess) -> dict[str, Any]:
        with s.lock:
            r = run_of(s, run_id)
            r.train(body.episodes)
            return {"id": run_id, **r.state()}

    @router.post("/api/runs/{run_id}/step", summary="One TD update", responses=ERRORS)
    def step(run_id: str, s: Sess) -> dict[str, Any]:
        with s.lock:
            r = run_of(s, run_id)
            r.step()
            return {"id": run_id, **r.state()}

    router.add_api_route(
        "/api/runs/{run_id}/stream",
        stream,
        methods=["GET"],
        summary="Train in pieces, each piece's state an event",
        responses=ERRORS,
    )
    return router


def stream(
    run_id: str,
    s: Sess,
    request: Request,
    episodes: Annotated[int, Query(ge=1, le=1_000_000)] = 1_000,
    piece: Annotated[int, Query(ge=1, le=1_000_000)] = 100,
) -> StreamingResponse:
    """Train ``episodes`` in pieces of ``piece``, each piece's state a server-sent event.
    Each piece runs in a worker thread; the stream stops when its client has gone, and
    after ``Limits.stream_seconds`` of work (its last event says so)."""
    r = run_of(s, run_id)
    if episodes > MOST_EVENTS * piece:
        raise UserError(
            f"{episodes:,} episodes in pieces of {piece:,} are more than {MOST_EVENTS:,} "
            "events: ask for bigger pieces"
        )
    if episodes > r.most_episodes:
        raise UserError(f"at most {r.most_episodes:,} episodes of this run a request")

    limits = request.app.state.store.limits
    cadence = FullStates(limits.full_state_seconds)

    def one_piece(n: int, last: bool) -> dict[str, Any]:
        with s.lock:
            r.train(n)
            return cadence.state_of(r, last)

    async def events() -> AsyncIterator[str]:
        done, started = 0, time.monotonic()
        bound = limits.stream_seconds
        while done < episodes:
            if await request.is_disconnected():
                return  # the client left: no more work
            if time.monotonic() - started > bound:
                reason = {"stopped": f"one stream works at most {bound:g} s", "done": done}
                yield f"event: stopped\ndata: {json.dumps(reason)}\n\n"
                return
            n = min(piece, episodes - done)
            state = await run_in_threadpool(one_piece, n, done + n == episodes)
            done += n
            yield f"data: {json.dumps({'id': run_id, **state})}\n\n"
        yield "event: done\ndata: {}\n\n"

    return StreamingResponse(events(), media_type="text/event-stream")


class FullStates:
    """When a stream's event carries the whole state (``Run.state``: the tables, the
    policies, the certificate) and when only ``Run.progress`` (episodes, steps, the
    curve): the first and the last event, and in between at most once every
    ``seconds`` and never more than a third of the time, however costly a state is.

    Examples
    --------
    >>> cadence = FullStates(1.0)
    >>> cadence.due(last=False), cadence.due(last=True)
    (True, True)
    """

    def __init__(self, seconds: float) -> None:
        self.seconds = seconds
        self.next_at = -float("inf")

    def due(self, last: bool) -> bool:
        return last or time.monotonic() >= self.next_at

    def state_of(self, run: Run, last: bool) -> dict[str, Any]:
        if not self.due(last):
            return run.progress()
        t0 = time.monotonic()
        state = run.state()
        cost = time.monotonic() - t0
        self.next_at = time.monotonic() + max(self.seconds, 2 * cost)
        return state


def examples_router() -> APIRouter:
    """The worked examples the page shows: the factory robot's route, Taxi's episodes."""
    router = APIRouter()

    @router.get("/api/route", summary="The factory robot's route and its Q-table", responses=ERRORS)
    def route(start: Location, end: Location) -> dict[str, Any]:
        result = optimal_route(start, end)
        corridors = [
            [a, b] for i, a in enumerate(LOCATIONS) for j, b in enumerate(LOCATIONS)
            if i < j and result.moves is not None and result.moves[i, j]
        ]  # fmt: skip
        return {**result.to_json(), "corridors": corridors}

    @router.get(
        "/api/taxi/episodes",
        summary="A trained and a random Taxi agent, one episode each",
        responses=ERRORS,
    )
    def taxi_episodes(seed: Annotated[int, Query(ge=0, le=2**32 - 1)] = 0) -> dict[str, Any]:
        return taxi.episodes(seed)

    return router
