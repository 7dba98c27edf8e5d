"""A MkDocs hook: the command line's reference, written from click's own help.

Where a page holds the marker ``<!-- qlearn-cli -->``, it becomes a section per
command (``qlearn``, ``qlearn train``, ``qlearn dqn train``, ...), each with the help
that ``qlearn ... --help`` prints, word for word, so the page cannot drift from the
commands."""

from __future__ import annotations

from collections.abc import Iterator
from typing import Any

import click

MARKER = "<!-- qlearn-cli -->"
WIDTH = 88  # the help's line width on the page


def _commands(
    command: click.Command, ctx: click.Context
) -> Iterator[tuple[click.Context, click.Command]]:
    """Every command under ``command``, depth first, each with its own context (so that
    its usage line reads ``qlearn GROUP NAME``), in the order ``--help`` lists them."""
    yield ctx, command
    if isinstance(command, click.Group):
        for name in command.list_commands(ctx):
            sub = command.get_command(ctx, name)
            if sub is not None and not sub.hidden:
                yield from _commands(sub, click.Context(sub, info_name=name, parent=ctx))


def cli_markdown() -> str:
    """The reference: a heading and the help of every command."""
    from qlearn.cli import main

    root = click.Context(main, info_name="qlearn", max_content_width=WIDTH, terminal_width=WIDTH)
    sections = []
    for ctx, command in _commands(main, root):
        path = ctx.command_path
        level = "#" * min(2 + path.count(" "), 4)
        sections.append(f"{level} `{path}`\n\n```text\n{command.get_help(ctx)}\n```\n")
    return "\n".join(sections)


def on_page_markdown(markdown: str, page: Any, config: Any, files: Any) -> str:
    """MkDocs' hook: the marker replaced by the reference."""
    return markdown.replace(MARKER, cli_markdown()) if MARKER in markdown else markdown
