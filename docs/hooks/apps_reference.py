"""A MkDocs hook: the applications' reference, written from qlearn's registry of them
(``qlearn.application``).

Where a page holds the marker ``<!-- qlearn-apps -->``, it becomes a section per
declared application: its title, its package's public names (mkdocstrings), and the
names it documents apart from their modules. A new application appears here by
declaring itself; no page names it."""

from __future__ import annotations

from typing import Any

MARKER = "<!-- qlearn-apps -->"


def apps_markdown() -> str:
    """A section per application, in the registry's order."""
    import qlearn  # noqa: F401  (declares the applications)
    from qlearn.application import applications

    sections = []
    for app in applications():
        parts = [f"## {app.title}\n\n::: {app.package}\n"]
        if app.documented_apart:
            names = ", ".join(f"`{n.rsplit('.', 1)[1]}`" for n in app.documented_apart)
            parts.append(
                f"{names} share their names with modules of the package, so they are "
                "documented from those modules:\n"
            )
            parts += [f"::: {app.package}.{name}\n" for name in app.documented_apart]
        sections.append("\n".join(parts))
    return "\n".join(sections)


def on_page_markdown(markdown: str, page: Any, config: Any, files: Any) -> str:
    """MkDocs' hook: the marker replaced by the reference."""
    return markdown.replace(MARKER, apps_markdown()) if MARKER in markdown else markdown
