"""``qlearn serve`` as a user runs it: it binds to 127.0.0.1, serves the page and the
API, and refuses a bad option in one line."""

import socket
import subprocess
import sys
import time

import httpx


def free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_serve_binds_to_localhost_and_serves_the_page(tmp_path):
    port = free_port()
    p = subprocess.Popen(
        [sys.executable, "-m", "qlearn", "serve", "--port", str(port), "--models", str(tmp_path)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        for _ in range(200):
            try:
                page = httpx.get(f"http://127.0.0.1:{port}/")
                break
            except httpx.TransportError:
                time.sleep(0.05)
        assert page.status_code == 200 and "data-cell" in page.text
        assert httpx.get(f"http://127.0.0.1:{port}/docs").status_code == 200
        listening = [
            c for c in open("/proc/net/tcp").read().splitlines()[1:] if f":{port:04X} " in c
        ]
        assert listening and all(c.split()[1].startswith("0100007F") for c in listening)
    finally:
        p.terminate()
        out, _ = p.communicate(timeout=20)
    assert f"http://127.0.0.1:{port}/" in out


def test_serve_refuses_bad_options_in_one_line(tmp_path):
    for args, message in (
        (["--port", "70000"], "70000 is not in the range 1<=x<=65535"),
        (["--models", str(tmp_path / "nowhere")], "does not exist"),
    ):
        r = subprocess.run(
            [sys.executable, "-m", "qlearn", "serve", *args],
            capture_output=True,
            text=True,
            timeout=60,
        )
        assert r.returncode == 2 and message in r.stderr
        assert len(r.stderr.strip().splitlines()) == 1
