"""``qlearn serve``: the local web page (the ``web`` extra: FastAPI on uvicorn)."""

from __future__ import annotations

import threading
import webbrowser
from pathlib import Path

import click

from qlearn.console import option
from qlearn.errors import UserError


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
    app = create_app(models=models)
    url = f"http://{host}:{port}/"
    click.echo(f"qlearn serves {url} (API docs: {url}docs); Ctrl-C stops it")
    if open_page:
        threading.Timer(1.0, webbrowser.open, args=(url,)).start()
    uvicorn.run(app, host=host, port=port, log_level="warning")
