"""What a user installs: the wheel and the sdist, not this tree.

Both are built from a copy of the tracked files (``python -m build``: the sdist, then
the wheel from the sdist), checked by ``twine check``, and compared: the wheel holds
every non-Python file the tree has under src/ (the page's files, the shipped models,
py.typed), the wheel built from the tree holds the same files as the one built from
the sdist, and both archives carry the licence. The wheel is then installed, without
``-e``, into a fresh virtual environment with its extras, and a handful of commands
run from an empty folder: the README's, ``qlearn serve`` in Chromium, ``qlearn
tictactoe verify``, one ``qlearn book`` figure, one small ``qlearn dqn train``."""

from __future__ import annotations

import json
import os
import re
import shutil
import socket
import subprocess
import sys
import tarfile
import time
import zipfile
from pathlib import Path

import pytest

from blocks import bash_paragraphs, commands, python_blocks
from browser import CHROMIUM, FLAGS, need_chromium

ROOT = Path(__file__).resolve().parents[1]
BIN = Path(sys.executable).parent
EXTRAS = "dqn,plot,web,export"
pytestmark = pytest.mark.xdist_group("wheel")  # one build and one venv for the module


def run(args: list[str], cwd: Path, env: dict[str, str] | None = None, timeout: float = 600):
    """``args`` in ``cwd``; the completed process, its failure shown in full."""
    r = subprocess.run(
        args, cwd=cwd, env=env, capture_output=True, text=True, stdin=subprocess.DEVNULL,
        timeout=timeout,
    )  # fmt: skip
    assert r.returncode == 0, f"{args}\n{r.stdout[-3000:]}\n{r.stderr[-3000:]}"
    return r


def tracked(under: str = "") -> list[str]:
    """The tree's tracked files (what a clone holds), relative to the root."""
    out = run(["git", "ls-files", "-z", "--", under or "."], ROOT).stdout
    return sorted(p for p in out.split("\0") if p and (ROOT / p).is_file())


def runtime_files(names: list[str]) -> set[str]:
    """The package's non-Python files among ``names`` (paths below ``qlearn/``)."""
    return {
        n for n in names
        if n.startswith("qlearn/") and not n.endswith((".py", "/"))
        and "/__pycache__/" not in n
    }  # fmt: skip


@pytest.fixture(scope="module")
def dist(tmp_path_factory) -> dict[str, Path]:
    """The sdist, the wheel built from it, and a wheel built straight from the tree."""
    tree = tmp_path_factory.mktemp("tree")
    for name in tracked():
        (tree / name).parent.mkdir(parents=True, exist_ok=True)
        shutil.copy2(ROOT / name, tree / name)
    out = tmp_path_factory.mktemp("dist")
    build = [sys.executable, "-m", "build", "--no-isolation"]
    run([*build, "--outdir", str(out)], tree)  # the sdist, then a wheel from the sdist
    run([*build, "--wheel", "--outdir", str(out / "from-tree")], tree)
    (sdist,) = out.glob("qlearn-*.tar.gz")
    (wheel,) = out.glob("qlearn-*.whl")
    (tree_wheel,) = (out / "from-tree").glob("qlearn-*.whl")
    return {"sdist": sdist, "wheel": wheel, "tree_wheel": tree_wheel}


def wheel_names(path: Path) -> list[str]:
    with zipfile.ZipFile(path) as z:
        return z.namelist()


def test_the_wheel_holds_every_runtime_file_of_the_tree(dist):
    in_tree = {p.removeprefix("src/") for p in runtime_files_of_tree()}
    assert in_tree >= {
        "qlearn/web/static/index.html",
        "qlearn/web/static/app.js",
        "qlearn/py.typed",
    }
    assert runtime_files(wheel_names(dist["wheel"])) == in_tree


def runtime_files_of_tree() -> set[str]:
    return {"src/" + n for n in runtime_files([p.removeprefix("src/") for p in tracked("src")])}


def test_the_sdist_builds_the_wheel_the_tree_builds(dist):
    def files(w):  # RECORD lists hashes: the same files, byte for byte, give the same
        return sorted(n for n in wheel_names(w) if not n.endswith("RECORD"))

    assert files(dist["wheel"]) == files(dist["tree_wheel"])
    with zipfile.ZipFile(dist["wheel"]) as a, zipfile.ZipFile(dist["tree_wheel"]) as b:
        differ = [n for n in files(dist["wheel"]) if a.read(n) != b.read(n)]
    assert not differ


def test_both_archives_carry_the_licence_and_the_metadata(dist):
    names = wheel_names(dist["wheel"])
    assert any(n.endswith(".dist-info/licenses/LICENSE") for n in names), names
    with tarfile.open(dist["sdist"]) as t:
        members = {m.name.split("/", 1)[1] for m in t.getmembers() if "/" in m.name}
    assert {"LICENSE", "README.md", "CHANGELOG.md", "pyproject.toml"} <= members
    (meta,) = [n for n in names if n.endswith(".dist-info/METADATA")]
    with zipfile.ZipFile(dist["wheel"]) as z:
        text = z.read(meta).decode()
    assert "License-Expression: MIT" in text and "Project-URL: Changelog" in text
    assert "Classifier: Programming Language :: Python :: 3.10" in text


def test_the_changelog_names_this_version_first():
    from qlearn._version import __version__

    text = (ROOT / "CHANGELOG.md").read_text()
    versions = re.findall(r"^## \[([^\]]+)\]", text, re.M)
    assert versions[0] == "Unreleased" and versions[1] == __version__, versions
    assert "keepachangelog.com" in text


def test_twine_finds_the_metadata_sound(dist):
    r = run([str(BIN / "twine"), "check", "--strict", str(dist["sdist"]), str(dist["wheel"])], ROOT)
    assert r.stdout.count("PASSED") == 2, r.stdout


@pytest.fixture(scope="module")
def installed(dist, tmp_path_factory) -> dict[str, str]:
    """A fresh venv holding the wheel and its extras (no -e, no tree on the path): the
    environment its commands run in (its bin first on PATH)."""
    venv = tmp_path_factory.mktemp("venv") / "v"
    uv = BIN / "uv"
    run([str(uv), "venv", "--quiet", "--python", sys.executable, str(venv)], ROOT)
    # Python writes its bytecode there, as on a user's machine (pip compiles it at
    # install; this machine's PYTHONDONTWRITEBYTECODE would make every command compile
    # numpy, scipy, numba and torch from source again: 54 s of CPU against 37 here).
    drop = ("PYTHONPATH", "VIRTUAL_ENV", "PYTHONDONTWRITEBYTECODE")
    env = {k: v for k, v in os.environ.items() if k not in drop}
    if env.get("PIP_FIND_LINKS"):  # as the Makefile installs torch: from the wheels on disk
        env["UV_FIND_LINKS"] = env["PIP_FIND_LINKS"]
    wheel = f"{dist['wheel']}[{EXTRAS}]"
    run(
        [str(uv), "pip", "install", "--quiet", "--python", str(venv / "bin" / "python"),
         "-c", str(ROOT / "constraints.txt"), wheel],
        ROOT, env,
    )  # fmt: skip
    env["PATH"] = f"{venv / 'bin'}{os.pathsep}{env['PATH']}"
    env["VIRTUAL_ENV"] = str(venv)
    return env


@pytest.fixture
def empty(tmp_path) -> Path:
    folder = tmp_path / "empty"
    folder.mkdir()
    return folder


def test_the_installed_qlearn_is_the_wheel_not_the_tree(installed, empty):
    out = run(["python", "-c", "import qlearn; print(qlearn.__file__)"], empty, installed).stdout
    assert out.strip().startswith(installed["VIRTUAL_ENV"]) and "site-packages" in out


def test_the_readme_runs_from_the_installed_wheel(installed, empty):
    readme = (ROOT / "README.md").read_text()
    for i, block in enumerate(python_blocks(readme)):
        (empty / f"block{i}.py").write_text(block)
        run(["python", f"block{i}.py"], empty, installed)
    lines = [c for p in bash_paragraphs(readme) for c in commands(p)]
    assert any(c.startswith("qlearn ") for c in lines)
    for line in lines:
        run(["bash", "-c", line], empty, installed)


def test_tictactoe_verify_a_book_figure_and_a_dqn_run(installed, empty):
    out = run(["qlearn", "tictactoe", "verify"], empty, installed).stdout
    assert "PASSED" in out
    run(["qlearn", "book", "8.2", "--runs", "1", "--plot", "fig.png"], empty, installed)
    assert (empty / "fig.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    dqn = "qlearn dqn train CartPole-v1 --steps 300 --learning-starts 50 --eval-episodes 2"
    dqn = [*dqn.split(), "--hidden", "16", "--out", "pole.safetensors", "--json"]
    result = json.loads(run(dqn, empty, installed).stdout)
    assert result["steps"] == 300 and result["saved"] == "pole.safetensors"
    assert (empty / "pole.safetensors").stat().st_size > 0


# Playwright's sync API in a process of its own: in a pytest-xdist worker it would
# leave its event loop to the browser tests that run there next.
PAGE_CHECK = """
import json, sys
from playwright.sync_api import sync_playwright
url, chromium, flags = sys.argv[1], sys.argv[2], json.loads(sys.argv[3])
with sync_playwright() as p:
    browser = p.chromium.launch(executable_path=chromium, args=flags, headless=True)
    page = browser.new_page()
    errors, failed = [], []
    page.on("pageerror", lambda e: errors.append(str(e)))
    page.on("console", lambda m: m.type == "error" and errors.append(f"{m.text} {m.location}"))
    page.on("response", lambda r: r.status >= 400 and failed.append(r.url))
    page.goto(url)
    # app.js ran: it filled the list of models from /api/models
    page.wait_for_function("document.querySelector('#model').options.length > 0")
    styled = page.evaluate(
        "[...document.styleSheets].some(s => (s.href || '').endsWith('style.css')"
        " && s.cssRules.length > 0)"
    )
    browser.close()
print(json.dumps({"errors": errors, "failed": failed, "styled": styled}))
"""


def test_qlearn_serve_from_the_wheel_loads_in_chromium(installed, empty):
    need_chromium()
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    server = subprocess.Popen(
        ["qlearn", "serve", "--port", str(port)], cwd=empty, env=installed,
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )  # fmt: skip
    try:
        for _ in range(400):
            try:
                socket.create_connection(("127.0.0.1", port), timeout=1).close()
                break
            except OSError:
                assert server.poll() is None, server.communicate()[1][-3000:]
                time.sleep(0.05)
        url = f"http://127.0.0.1:{port}/"
        args = [sys.executable, "-c", PAGE_CHECK, url, CHROMIUM, json.dumps(FLAGS)]
        seen = json.loads(run(args, empty, timeout=120).stdout)
        assert not seen["errors"] and not seen["failed"], seen
        assert seen["styled"]  # style.css was served and read
    finally:
        server.terminate()
        server.communicate(timeout=20)
