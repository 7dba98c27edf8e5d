"""kill -9 during saves: 100 kills for each file kind. Every kill leaves the previous
file loadable, and after the next save no temporary file is left in the folder."""

from __future__ import annotations

import os
import signal
import time

import numpy as np
import pytest

import qlearn
from qlearn.io import load_npz, load_safetensors, save_npz, save_safetensors

KILLS = 100


def _npz(path, i):
    rng = np.random.default_rng(i)  # random tables compress slowly: kills land mid-write
    save_npz(
        path,
        {"tables": rng.random((1, 300, 300)), "allowed": np.ones((300, 300), bool)},
        {"kind": "tabular", "generation": i},
    )


def _safetensors(path, i):
    rng = np.random.default_rng(i)
    save_safetensors(
        path, {"w": rng.random((1500, 1500)).astype(np.float32)}, {"kind": "dqn", "generation": i}
    )


KINDS = {
    "npz": (_npz, lambda p: load_npz(p, kind="tabular")),
    "safetensors": (_safetensors, lambda p: load_safetensors(p, kind="dqn")),
}


def _temporaries(folder):
    return sorted(p.name for p in folder.iterdir() if p.name.endswith(".tmp"))


@pytest.mark.timeout(300)
@pytest.mark.parametrize("kind", sorted(KINDS))
def test_kill_9_during_saves_never_loses_the_file(kind, tmp_path):
    save, load = KINDS[kind]
    path = tmp_path / f"model.{kind}"
    save(path, 0)
    rng = np.random.default_rng(1)
    left_behind = 0
    for k in range(KILLS):
        pid = os.fork()
        if pid == 0:  # the writer: saves until it is killed
            try:
                i = 1
                while True:
                    save(path, i)
                    i += 1
            finally:
                os._exit(0)
        if k % 2:  # at a random moment
            time.sleep(float(rng.uniform(0.0, 0.06)))
        else:  # while the temporary is being written: the worst moment
            deadline = time.monotonic() + 2.0
            while not _temporaries(tmp_path) and time.monotonic() < deadline:
                time.sleep(0.0002)
        os.kill(pid, signal.SIGKILL)
        os.waitpid(pid, 0)
        left_behind += len(_temporaries(tmp_path)) > 0
        arrays, meta = load(path)  # the previous file, or the new one: whole either way
        assert meta["generation"] >= 0 and len(arrays) >= 1, k
        save(path, 10**6 + k)  # the next save removes what the killed writer left
        assert _temporaries(tmp_path) == [], k
    # Many kills land mid-write, leaving a temporary (else the test would test nothing).
    assert left_behind >= KILLS // 4, left_behind


def test_a_killed_writers_temporary_is_removed_by_the_next_load(tmp_path):
    path = tmp_path / "m.npz"
    qlearn.QLearning().fit("FrozenLake-v1", episodes=10, seed=0)
    _npz(path, 0)
    pid = os.fork()
    if pid == 0:
        os._exit(0)
    os.waitpid(pid, 0)  # a process id that is gone now
    stale = tmp_path / f".m.npz.qlearn-{pid}.abc123.tmp"
    stale.write_bytes(b"half a file")
    mine = tmp_path / f".m.npz.qlearn-{os.getpid()}.def456.tmp"  # a live writer's: kept
    mine.write_bytes(b"being written")
    load_npz(path, kind="tabular")
    assert not stale.exists() and mine.exists()
