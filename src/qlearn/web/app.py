"""``qlearn serve``'s application: the HTTP API under /api (OpenAPI docs at /docs;
``api.py``, one router per area of the page) and the page, HTML, CSS and JavaScript
served from the package itself (no build step, no CDN).

A user's mistake the library catches (a taken square, an unknown model) is a 400 with
its one-line message; no request reaches a 500 on purpose. A browser is a session (a
cookie); its games and runs are its own (``sessions.py``).
"""

from __future__ import annotations

from pathlib import Path

from fastapi import FastAPI, Request
from fastapi.responses import FileResponse, JSONResponse
from fastapi.staticfiles import StaticFiles

from qlearn.errors import UserError
from qlearn.web.api import examples_router, games_router, runs_router
from qlearn.web.games import Models
from qlearn.web.sessions import Limits, SessionStore

STATIC = Path(__file__).parent / "static"


async def user_error(request: Request, exc: Exception) -> JSONResponse:
    """Every UserError a request meets: a 400 with its one line."""
    return JSONResponse({"detail": str(exc)}, status_code=400)


def page() -> FileResponse:
    """The page itself."""
    return FileResponse(STATIC / "index.html")


def create_app(*, models: Path | None = None, limits: Limits | None = None) -> FastAPI:
    """The application; ``models`` is the folder of extra tic-tac-toe models.

    Example:
        >>> app = create_app()
        >>> sorted(p for p in app.openapi()["paths"] if p.startswith("/api/games"))[:2]
        ['/api/games', '/api/games/{game_id}']
    """
    app = FastAPI(
        title="qlearn",
        description="Play tic-tac-toe against the agent, watch Q-learning learn, look "
        "inside the table.",
        version="1",
    )
    app.state.store = SessionStore(limits or Limits())
    app.mount("/static", StaticFiles(directory=STATIC), name="static")
    app.add_exception_handler(UserError, user_error)
    app.add_api_route("/", page, methods=["GET"], include_in_schema=False)
    app.include_router(games_router(Models(models)))
    app.include_router(runs_router())
    app.include_router(examples_router())
    return app
