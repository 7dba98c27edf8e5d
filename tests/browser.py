"""Debian's Chromium driven by Playwright, as the browser tests use it: where it is,
the flags a closed network and a container need, and a screenshot that
QLEARN_SCREENSHOTS=DIR keeps."""

from __future__ import annotations

import os
import shutil
from pathlib import Path

import pytest

CHROMIUM = "/usr/bin/chromium"
FLAGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--no-first-run",
]


def need_chromium() -> None:
    """Skip the module where Chromium is missing; in CI, fail instead (.ci/run installs it)."""
    if Path(CHROMIUM).exists():
        return
    if os.environ.get("CI") == "true":
        raise RuntimeError(f"{CHROMIUM} is missing: .ci/run installs it with apt-get")
    pytest.skip(
        f"no {CHROMIUM} (apt-get install -y chromium chromium-driver)", allow_module_level=True
    )


def screenshot(page, name: str, tmp_path: Path) -> Path:
    """A full-page screenshot in tmp_path, copied to $QLEARN_SCREENSHOTS where set."""
    path = tmp_path / name
    page.screenshot(path=str(path), full_page=True)
    keep = os.environ.get("QLEARN_SCREENSHOTS")
    if keep:
        Path(keep).mkdir(parents=True, exist_ok=True)
        shutil.copy(path, Path(keep) / name)
    return path
