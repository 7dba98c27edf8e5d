"""``qlearn serve``: the local web page (the ``web`` extra: FastAPI on uvicorn).

A local server: it binds to 127.0.0.1 by default, and a connection's limits are set
here (uvicorn's keep-alive timeout and concurrency limit, and a deadline on a request's
head that uvicorn lacks). Exposed beyond this machine, put it behind a reverse proxy
that sets its own limits."""

from __future__ import annotations

import socket
import threading
import webbrowser
from pathlib import Path
from typing import Any

import click

from qlearn.console import FiniteFloatRange, option
from qlearn.errors import UserError, shown


@click.command("serve")
@option("--host", default="127.0.0.1", show_default=True, help="the address to listen on")
@option("--port", type=click.IntRange(1, 65535), default=8000, show_default=True, help="the port")
@option("--open", "open_page", is_flag=True, help="open the page in a browser")
@option(
    "--models",
    type=click.Path(exists=True, file_okay=False, path_type=Path),
    help="a folder of tic-tac-toe models (.npz) the page may play, besides the shipped ones",
)
@option(
    "--timeout-keep-alive",
    type=click.IntRange(1, 300),
    default=5,
    show_default=True,
    help="seconds an idle kept-alive connection is held open",
)
@option(
    "--header-timeout",
    type=FiniteFloatRange(0.1, 300),
    default=10.0,
    show_default=True,
    help="seconds a connection may take to send a request's head (a client that sends "
    "half of one is let go)",
)
@option(
    "--limit-concurrency",
    type=click.IntRange(1, 100_000),
    default=200,
    show_default=True,
    help="connections and requests at once; past it a request gets 503",
)
def serve(
    host: str,
    port: int,
    open_page: bool,
    models: Path | None,
    timeout_keep_alive: int,
    header_timeout: float,
    limit_concurrency: int,
) -> None:
    """A local web page: play tic-tac-toe, watch Q-learning learn, look inside the table.

    A local server: to reach it from other machines, put it behind a reverse proxy."""
    try:
        import uvicorn  # the web extra's gate

        from qlearn.web.app import create_app
    except ImportError as e:
        raise UserError(
            f"qlearn serve needs the web extra: pip install 'qlearn[web]' ({e})"
        ) from None
    sock = listening_socket(host, port)  # refused in one line, before the app is built
    app = create_app(models=models)
    url = f"http://{host}:{port}/"
    click.echo(f"qlearn serves {url} (API docs: {url}docs); Ctrl-C stops it")
    if open_page:
        threading.Timer(1.0, webbrowser.open, args=(url,)).start()
    # SIGTERM or Ctrl-C: open streams get 5 s to end, then are cancelled (a piece of
    # work in a thread is bounded, so the process ends soon after)
    config = uvicorn.Config(
        app,
        log_level="warning",
        timeout_graceful_shutdown=5,
        timeout_keep_alive=timeout_keep_alive,
        limit_concurrency=limit_concurrency,
        http=head_deadline(header_timeout),
    )
    server = uvicorn.Server(config)
    server.run(sockets=[sock])


def head_deadline(seconds: float) -> type:
    """uvicorn's h11 protocol with a deadline on each request's head: a connection that
    has not sent a whole request head ``seconds`` after it opened (or after its last
    response) is closed. uvicorn itself waits for ever, so 200 half-sent requests held
    200 connections open.

    Examples
    --------
    >>> head_deadline(10.0).head_seconds
    10.0
    """
    from uvicorn.protocols.http.h11_impl import H11Protocol

    class HeadDeadline(H11Protocol):
        head_seconds = seconds
        _head_timer: Any = None

        def connection_made(self, transport: Any) -> None:
            super().connection_made(transport)
            self._arm()

        def handle_events(self) -> None:
            super().handle_events()
            if self.cycle is not None and not self.cycle.response_complete and self._head_timer:
                self._head_timer.cancel()  # a whole head came: the request runs
                self._head_timer = None

        def on_response_complete(self) -> None:
            super().on_response_complete()
            self._arm()  # the next request's head has the same deadline

        def connection_lost(self, exc: Exception | None) -> None:
            if self._head_timer is not None:
                self._head_timer.cancel()
            super().connection_lost(exc)

        def _arm(self) -> None:
            if self._head_timer is not None:
                self._head_timer.cancel()
            self._head_timer = self.loop.call_later(self.head_seconds, self._too_slow)

        def _too_slow(self) -> None:
            self._head_timer = None
            waiting = self.cycle is None or self.cycle.response_complete
            if waiting and not self.transport.is_closing():
                self.transport.close()

    return HeadDeadline


def listening_socket(host: str, port: int) -> socket.socket:
    """A socket bound to (host, port) and listening, or a UserError naming why not: a
    host that does not resolve or is not this machine's, a port in use or not allowed.

    Examples
    --------
    >>> listening_socket("no-such-host.invalid", 8000)
    Traceback (most recent call last):
    ...
    qlearn.errors.UserError: --host 'no-such-host.invalid': ...
    """
    try:
        family, kind, proto, _, address = socket.getaddrinfo(
            host, port, type=socket.SOCK_STREAM, flags=socket.AI_PASSIVE
        )[0]
    except (socket.gaierror, UnicodeError) as e:
        raise UserError(f"--host {shown(host)}: {getattr(e, 'strerror', None) or e}") from None
    sock = socket.socket(family, kind, proto)
    try:
        sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        sock.bind(address)
        sock.listen(128)
    except OSError as e:
        sock.close()
        raise UserError(f"cannot listen on {shown(host)} port {port}: {e.strerror}") from None
    return sock
