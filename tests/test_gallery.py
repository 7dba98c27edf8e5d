"""The gallery (docs/gallery.md, and README's picture) is made by one script: it runs,
small, and writes every picture they show."""

import re
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_the_gallery_script_makes_every_picture_the_gallery_shows(tmp_path):
    r = subprocess.run(
        [
            sys.executable,
            str(ROOT / "examples" / "make_gallery.py"),
            "--out",
            str(tmp_path),
            "--quick",
        ],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert r.returncode == 0, r.stderr
    pages = (ROOT / "docs" / "gallery.md").read_text() + (ROOT / "README.md").read_text()
    shown = set(re.findall(r"gallery/([\w.]+\.png)", pages))
    made = {p.name for p in tmp_path.glob("*.png")}
    assert shown and shown <= made
    assert all((ROOT / "docs" / "gallery" / name).exists() for name in shown)
    assert all(p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" for p in tmp_path.glob("*.png"))
