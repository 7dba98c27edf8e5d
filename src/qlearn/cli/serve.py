"""``qlearn serve``: the local web page (the ``web`` extra: FastAPI on uvicorn)."""

from __future__ import annotations

import socket
import threading
import webbrowser
from pathlib import Path

import click

from qlearn.console import option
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
def serve(host: str, port: int, open_page: bool, models: Path | None) -> None:
    """A local web page: play tic-tac-toe, watch Q-learning learn, look inside the table."""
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
    config = uvicorn.Config(app, log_level="warning", timeout_graceful_shutdown=5)
    server = uvicorn.Server(config)
    server.run(sockets=[sock])


def listening_socket(host: str, port: int) -> socket.socket:
    """A socket bound to (host, port) and listening, or a UserError naming why not: a
    host that does not resolve or is not this machine's, a port in use or not allowed.

    Example:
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
