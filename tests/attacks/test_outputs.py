"""One rule for every output path (qlearn.io.output_target), attacked at the command
line and in Python: an existing path that is not a regular file (a device node of our
own, a FIFO, a socket, a folder) is refused in one line before any work and left as
it was; a symlink is written through to its target; a qlearn model file is not
replaced by another kind of output without --force; a place that takes no file
(/proc) is refused before the work, not after it; `-` is standard output where a
command offers it."""

from __future__ import annotations

import hashlib
import os
import socket
import stat
from pathlib import Path

import numpy as np
import pytest

import qlearn
from cli_runner import run_cli
from qlearn.errors import UserError
from qlearn.io import check_writable, model_kind, output_target, replacing_models, save_npz

pytestmark = pytest.mark.xdist_group("outputs")  # the models below are made once


@pytest.fixture(scope="module")
def models(tmp_path_factory) -> dict[str, Path]:
    """A tabular model and a DQN model, made once (the commands below read them)."""
    folder = tmp_path_factory.mktemp("models")
    agent = qlearn.QLearning()
    agent.fit("frozenlake", episodes=20, seed=0)
    agent.save(folder / "lake.npz")
    r = run_cli(
        "dqn", "train", "CartPole-v1", "--steps", "60", "--learning-starts", "20",
        "--batch-size", "8", "--eval-episodes", "1", "--hidden", "8",
        "--run-dir", folder / "run", "--out", folder / "pole.safetensors",
    )  # fmt: skip
    assert r.returncode == 0, r.stderr
    return {"npz": folder / "lake.npz", "dqn": folder / "pole.safetensors"}


def commands(models: dict[str, Path], out: Path) -> dict[str, list[object]]:
    """The issue's three, and every other kind of output a command writes."""
    return {
        "book --plot": ["book", "8.2", "--runs", "1", "--plot", out],
        "dqn export --onnx": ["dqn", "export", models["dqn"], "--onnx", out],
        "export --json --out": ["export", models["npz"], "--json", "--out", out],
        "train --out": ["train", "frozenlake", "--episodes", "10", "--out", out],
        "train --plot": ["train", "frozenlake", "--episodes", "10", "--plot", out],
        "train --plot-policy": ["train", "frozenlake", "--episodes", "10", "--plot-policy", out],
        "dqn train --plot": ["dqn", "train", "CartPole-v1", "--steps", "30", "--plot", out],
        "route --plot": ["route", "L1", "L9", "--plot", out],
    }


NAMES = list(commands({"npz": Path(), "dqn": Path()}, Path()))


def refused(r, *words: str) -> None:
    assert r.returncode == 2, (r.stdout, r.stderr)
    assert r.stderr.count("\n") == 1 and "Traceback" not in r.stderr, r.stderr
    assert all(w in r.stderr for w in words), r.stderr
    assert r.stdout == "", r.stdout  # refused before any work: nothing trained or printed


def _device(path: Path) -> bool:
    """A character device of our own at ``path`` (the numbers of /dev/full), where the
    process may make one (root, as CI runs)."""
    try:
        os.mknod(path, stat.S_IFCHR | 0o666, os.makedev(1, 7))
    except PermissionError:
        return False
    return True


@pytest.mark.parametrize("name", NAMES)
def test_a_device_node_is_refused_and_left_a_device(name, models, tmp_path):
    node = tmp_path / "full"
    if not _device(node):
        pytest.skip("mknod needs root")
    refused(run_cli(*commands(models, node)[name], cwd=tmp_path), "character device")
    assert stat.S_ISCHR(os.lstat(node).st_mode)


def test_dev_full_itself_is_refused_and_left_a_device(models, tmp_path):
    for args in list(commands(models, Path("/dev/full")).values())[:3]:
        refused(run_cli(*args, cwd=tmp_path), "/dev/full is a character device")
    assert stat.S_ISCHR(os.stat("/dev/full").st_mode)


@pytest.mark.parametrize("name", NAMES)
def test_a_fifo_is_refused_without_hanging(name, models, tmp_path):
    fifo = tmp_path / "fifo"
    os.mkfifo(fifo)
    refused(run_cli(*commands(models, fifo)[name], cwd=tmp_path), "is a FIFO")
    assert stat.S_ISFIFO(os.lstat(fifo).st_mode)


def test_a_socket_is_refused(models, tmp_path):
    path = tmp_path / "s.sock"
    with socket.socket(socket.AF_UNIX) as s:
        s.bind(str(path))
        refused(run_cli(*commands(models, path)["export --json --out"]), "is a socket")
    assert stat.S_ISSOCK(os.lstat(path).st_mode)


@pytest.mark.parametrize("name", NAMES)
def test_a_folder_is_refused(name, models, tmp_path):
    folder = tmp_path / "folder"
    folder.mkdir()
    r = run_cli(*commands(models, folder)[name], cwd=tmp_path)
    assert r.returncode == 2 and "Traceback" not in r.stderr and "folder" in r.stderr
    assert folder.is_dir() and not any(folder.iterdir())


@pytest.mark.parametrize("name", ["book --plot", "export --json --out", "train --out"])
def test_a_symlink_is_written_through_to_its_target(name, models, tmp_path):
    target = tmp_path / "elsewhere" / "target.out"
    target.parent.mkdir()
    target.write_bytes(b"old")
    link = tmp_path / "link.out"
    link.symlink_to(target)
    r = run_cli(*commands(models, link)[name], cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert link.is_symlink() and os.readlink(link) == str(target)
    assert target.read_bytes() != b"old" and target.stat().st_size > 100
    assert sorted(p.name for p in target.parent.iterdir()) == ["target.out"]  # no temporary


def test_a_loop_of_links_is_refused(models, tmp_path):
    (tmp_path / "a").symlink_to(tmp_path / "b")
    (tmp_path / "b").symlink_to(tmp_path / "a")
    for args in commands(models, tmp_path / "a").values():
        refused(run_cli(*args, cwd=tmp_path), "loop of symbolic links")
    r = run_cli("dqn", "export", tmp_path / "a", "--onnx", tmp_path / "o.onnx")
    refused(r, "loop of symbolic links")


def digest(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


@pytest.mark.parametrize("name", [n for n in NAMES if n != "train --out"])
def test_a_model_file_is_kept_without_force(name, models, tmp_path):
    kept = tmp_path / "kept.npz"
    kept.write_bytes(models["npz"].read_bytes())
    before = digest(kept)
    refused(run_cli(*commands(models, kept)[name], cwd=tmp_path), "holds a qlearn tabular model")
    assert digest(kept) == before


def test_a_model_of_another_kind_is_kept_without_force(models, tmp_path):
    kept = tmp_path / "kept.safetensors"
    kept.write_bytes(models["dqn"].read_bytes())
    refused(run_cli(*commands(models, kept)["train --out"], cwd=tmp_path), "qlearn dqn model")
    assert model_kind(kept) == "dqn"


@pytest.mark.parametrize("name", ["book --plot", "export --json --out", "dqn export --onnx"])
def test_force_replaces_a_model_file(name, models, tmp_path):
    kept = tmp_path / "kept.npz"
    kept.write_bytes(models["npz"].read_bytes())
    r = run_cli(*commands(models, kept)[name], "--force", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert model_kind(kept) is None


def test_a_model_of_its_own_kind_is_replaced(models, tmp_path):
    out = tmp_path / "again.npz"
    out.write_bytes(models["npz"].read_bytes())
    r = run_cli(*commands(models, out)["train --out"], cwd=tmp_path)
    assert (
        r.returncode == 0 and model_kind(out) == "tabular" and digest(out) != digest(models["npz"])
    )


@pytest.mark.parametrize("name", NAMES)
def test_a_place_that_takes_no_file_is_refused_before_the_work(name, models, tmp_path):
    refused(run_cli(*commands(models, Path("/proc/x.png"))[name], cwd=tmp_path), "/proc")


def test_a_missing_folder_is_refused(models, tmp_path):
    refused(run_cli(*commands(models, tmp_path / "no" / "x.png")["book --plot"]), "does not exist")


def test_dash_is_standard_output_where_offered_and_refused_elsewhere(models, tmp_path):
    r = run_cli("export", models["npz"], "--json", "--out", "-", cwd=tmp_path)
    assert r.returncode == 0 and r.stdout.startswith('{"format": "qlearn-q-table"')
    assert not (tmp_path / "-").exists()
    for name in ("book --plot", "train --out", "dqn export --onnx"):
        refused(run_cli(*commands(models, Path("-"))[name], cwd=tmp_path), "standard output")
    assert not (tmp_path / "-").exists()


# ------------------------------------------------------------------ Python API
def test_the_api_refuses_a_device_a_fifo_and_a_folder(tmp_path):
    agent = qlearn.QLearning()
    agent.fit("frozenlake", episodes=5, seed=0)
    fifo = tmp_path / "fifo"
    os.mkfifo(fifo)
    for path, words in [("/dev/full", "character device"), (fifo, "FIFO"), (tmp_path, "folder")]:
        with pytest.raises(UserError, match=words):
            agent.save(path)
        with pytest.raises(UserError, match=words):
            agent.export_json(path)
    assert stat.S_ISCHR(os.stat("/dev/full").st_mode) and stat.S_ISFIFO(os.lstat(fifo).st_mode)


def test_the_api_keeps_a_model_unless_told(tmp_path):
    model = tmp_path / "m.npz"
    save_npz(model, {"q": np.zeros((2, 2))}, {"kind": "tabular"})
    agent = qlearn.QLearning()
    agent.fit("frozenlake", episodes=5, seed=0)
    with pytest.raises(UserError, match="holds a qlearn tabular model; write within"):
        agent.export_json(model)
    with pytest.raises(UserError, match="holds a qlearn tabular model"):
        output_target(model, model="linear")
    assert model_kind(model) == "tabular"
    with replacing_models():
        agent.export_json(model)
    assert model_kind(model) is None and model.read_text().startswith("{")


def test_check_writable_probes_the_folder_and_leaves_nothing(tmp_path):
    assert check_writable(tmp_path / "x.png") == tmp_path / "x.png"
    assert list(tmp_path.iterdir()) == []
    with pytest.raises(UserError, match="cannot write in /proc"):
        check_writable("/proc/x.png")


@pytest.mark.parametrize("content", [b"", b"\x00" * 8, b"PK\x03\x04junk", b"\xff" * 64])
def test_model_kind_of_a_foreign_file_is_none(content, tmp_path):
    path = tmp_path / "f"
    path.write_bytes(content)
    assert model_kind(path) is None
