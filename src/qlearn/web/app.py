"""``qlearn serve``'s application: the HTTP API under /api (OpenAPI docs at /docs;
``api.py``, one router per area of the page) and the page, HTML, CSS and JavaScript
served from the package itself (no build step, no CDN).

A user's mistake the library catches (a taken square, an unknown model) is a 400 with
its one-line message; no request reaches a 500 on purpose. A browser is a session (a
cookie); its games and runs are its own (``sessions.py``).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from fastapi import FastAPI, HTTPException, Request
from fastapi.exceptions import RequestValidationError
from fastapi.responses import FileResponse, JSONResponse
from fastapi.staticfiles import StaticFiles

from qlearn.errors import UserError
from qlearn.web.api import examples_router, games_router, runs_router
from qlearn.web.games import Models
from qlearn.web.sessions import Limits, SessionStore

STATIC = Path(__file__).parent / "static"


async def user_error(request: Request, exc: Exception) -> JSONResponse:
    """Every UserError a request meets: a 400 with its one line."""
    return JSONResponse({"detail": _safe(str(exc))}, status_code=400)


def _safe(text: Any, most: int = 200) -> str:
    """``text`` as JSON can always carry it: lone surrogates replaced, cut to ``most``."""
    s = str(text).encode("utf-8", "replace").decode("utf-8")
    return s if len(s) <= most else s[: most - 3] + "..."


async def invalid_request(request: Request, exc: Exception) -> JSONResponse:
    """A body or parameter pydantic refuses: a 422 naming where and why, never echoing
    the input (it may be NaN, a lone surrogate or megabytes, which JSON cannot or
    should not carry back)."""
    errors = exc.errors() if isinstance(exc, RequestValidationError) else []
    detail = [
        {
            "type": _safe(e.get("type", ""), 60),
            "loc": [x if isinstance(x, int) else _safe(x, 60) for x in e.get("loc", ())][:8],
            "msg": _safe(e.get("msg", "")),
        }
        for e in errors[:20]
    ]
    return JSONResponse({"detail": detail}, status_code=422)


MOST_BODY = 64 * 1024  # bytes: the largest body any endpoint needs is under 1 KB


class BodyLimit:
    """ASGI middleware: a request body over ``most`` bytes is a 413, refused from its
    Content-Length before it is read, or as soon as a body sent without one passes
    the bound (so no handler parses megabytes on the event loop)."""

    def __init__(self, app: Any, most: int = MOST_BODY) -> None:
        self.app, self.most = app, most

    async def __call__(self, scope: Any, receive: Any, send: Any) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        length = dict(scope.get("headers", ())).get(b"content-length")
        if length is not None and (not length.isdigit() or int(length) > self.most):
            response = JSONResponse(
                {"detail": f"a request body is at most {self.most:,} bytes"}, status_code=413
            )
            await response(scope, receive, send)
            return
        received = 0

        async def limited() -> Any:
            nonlocal received
            message = await receive()
            if message["type"] == "http.request":
                received += len(message.get("body", b""))
                if received > self.most:
                    raise HTTPException(413, f"a request body is at most {self.most:,} bytes")
            return message

        await self.app(scope, limited, send)


def page() -> FileResponse:
    """The page itself."""
    return FileResponse(STATIC / "index.html")


def create_app(*, models: Path | None = None, limits: Limits | None = None) -> FastAPI:
    """The application; ``models`` is the folder of extra tic-tac-toe models.

    Examples
    --------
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
    app.add_exception_handler(RequestValidationError, invalid_request)
    app.add_middleware(BodyLimit)
    app.add_api_route("/", page, methods=["GET"], include_in_schema=False)
    app.include_router(games_router(Models(models)))
    app.include_router(runs_router())
    app.include_router(examples_router())
    return app
