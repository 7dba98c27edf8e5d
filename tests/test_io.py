"""Saving: round trip, atomic writes, and refusal of corrupt, foreign, newer and pickled files."""

import errno
import json
import pickle
import zipfile

import numpy as np
import pytest

import qlearn
from qlearn import UserError
from qlearn.io import ModelFileError, load_npz, save_npz


@pytest.mark.parametrize(
    "cls", [qlearn.QLearning, qlearn.Sarsa, qlearn.ExpectedSarsa, qlearn.DoubleQLearning]
)
def test_round_trip(tmp_path, cls, taxi):
    agent = cls(alpha=qlearn.linear(0.5, 0.1, episodes=500), gamma=0.7, epsilon=0.2)
    agent.fit(taxi, episodes=1_000, seed=4)
    path = tmp_path / "agent.npz"
    agent.save(path)
    back = qlearn.TabularAgent.load(path)
    assert type(back) is cls
    assert np.array_equal(back.tables, agent.tables)
    assert back.config == agent.config
    assert back.env_id == taxi.env_id and back.seed == 4
    assert np.array_equal(back.policy(), agent.policy())
    assert cls.load(path).config == agent.config


def test_load_with_wrong_class_is_refused(tmp_path, taxi):
    agent = qlearn.Sarsa()
    agent.fit(taxi, episodes=100, seed=0)
    agent.save(tmp_path / "s.npz")
    with pytest.raises(ModelFileError, match="holds a sarsa agent, not q"):
        qlearn.QLearning.load(tmp_path / "s.npz")


def test_save_is_atomic_and_leaves_no_temporary(tmp_path, monkeypatch):
    path = tmp_path / "m.npz"
    save_npz(path, {"x": np.ones(3)}, {"kind": "demo"})
    import os

    def boom(*a, **k):
        raise OSError(errno.ENOSPC, "No space left on device", a[0])

    monkeypatch.setattr(os, "replace", boom)
    with pytest.raises(OSError, match="No space left") as raised:
        save_npz(path, {"x": np.zeros(3)}, {"kind": "demo"})
    assert raised.value.filename == str(path)  # the user's file, not the temporary
    arrays, _ = load_npz(path)
    assert np.array_equal(arrays["x"], np.ones(3))  # the old file is intact
    assert [p.name for p in tmp_path.iterdir()] == ["m.npz"]


def _write_missing(path):
    pass


def _write_junk(path):
    path.write_bytes(b"not a zip at all")


def _write_foreign(path):
    np.savez(path, q=np.zeros(3))


def _write_pickled_array(path):
    np.savez(path, q=np.array([{"a": 1}], dtype=object))


def _write_raw_pickle(path):
    path.write_bytes(pickle.dumps({"q": 1}))


def _write_empty_metadata(path):
    np.savez(path, __metadata__=np.frombuffer(b"{}", np.uint8))


@pytest.mark.parametrize(
    "write,message",
    [
        (_write_missing, "no such file"),
        (_write_junk, "not a qlearn model file"),
        (_write_foreign, "no qlearn metadata"),
        (_write_pickled_array, "not a qlearn model file"),
        (_write_raw_pickle, "not a qlearn model file"),
        (_write_empty_metadata, "foreign metadata"),
    ],
)
def test_refusals(tmp_path, write, message):
    path = tmp_path / "m.npz"
    write(path)
    with pytest.raises(ModelFileError, match=message):
        load_npz(path)


def test_newer_format_is_refused(tmp_path):
    path = tmp_path / "new.npz"
    meta = {"format": "qlearn", "format_version": 99, "kind": "tabular"}
    np.savez(path, __metadata__=np.frombuffer(json.dumps(meta).encode(), np.uint8))
    with pytest.raises(ModelFileError, match="newer qlearn .*format 99"):
        load_npz(path)


def test_truncated_file_is_refused(tmp_path, taxi):
    agent = qlearn.QLearning()
    agent.fit(taxi, episodes=100, seed=0)
    path = tmp_path / "a.npz"
    agent.save(path)
    data = path.read_bytes()
    path.write_bytes(data[: len(data) // 2])
    with pytest.raises(ModelFileError):
        qlearn.TabularAgent.load(path)
    assert zipfile.is_zipfile(tmp_path / "a.npz") is False


def test_untrained_agent_cannot_save(tmp_path):
    with pytest.raises(UserError, match="has not been trained"):
        qlearn.QLearning().save(tmp_path / "x.npz")


def test_one_test_of_an_integer_and_of_a_real_number_for_every_check():
    """errors.is_integer and is_real: what every count, index and rate must be."""
    import numpy as np

    from qlearn.errors import is_integer, is_real

    for v in (0, -3, np.int8(2), np.uint64(2**63)):
        assert is_integer(v) and is_real(v)
    for v in (True, np.bool_(False), 2.0, "2", None, 1j):
        assert not is_integer(v)
    for v in (0.5, np.float32(0.5), float("inf")):
        assert is_real(v) and not is_integer(v)
    for v in (True, "0.5", 1j, np.complex128(1), None, [0.5]):
        assert not is_real(v)
