"""Hostile files against every loader: pickles in every container, truncations, random
bytes, newer formats, wrong algorithms, wrong environments, NaN tables. Each is
refused with a ModelFileError (a UserError), and none runs code."""

from __future__ import annotations

import io
import json
import pickle
import zipfile
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import qlearn
from qlearn import ModelFileError, UserError
from qlearn.apps.tictactoe import SHIPPED, load_model
from qlearn.io import load_npz, load_safetensors, save_safetensors

MARKER = "pwned"


class _Evil:
    """Unpickling it writes a marker file: proof that code ran."""

    def __init__(self, folder: Path) -> None:
        self.folder = folder

    def __reduce__(self):  # noqa: D105
        return (Path.write_text, (self.folder / MARKER, "code ran"))


def _npz_bytes(arrays: dict, meta: dict | None) -> bytes:
    payload = dict(arrays)
    if meta is not None:
        payload["__metadata__"] = np.frombuffer(json.dumps(meta).encode(), np.uint8)
    buf = io.BytesIO()
    np.savez(buf, **payload)
    return buf.getvalue()


def _good_meta(**changes) -> dict:
    meta = {
        "format": "qlearn",
        "format_version": 1,
        "kind": "tabular",
        "algorithm": "q",
        "config": {"alpha": 0.1, "gamma": 0.6, "epsilon": 0.1},
        "env_id": "FrozenLake-v1",
        "env_kwargs": {},
        "seed": 0,
    }
    meta.update(changes)
    return {k: v for k, v in meta.items() if v != "DROP"}


def _tables(S=16, A=4):
    return {"tables": np.zeros((1, S, A)), "allowed": np.ones((S, A), bool)}


def _hostile(folder: Path) -> dict[str, bytes]:
    evil = pickle.dumps(_Evil(folder))
    npz_with_pickle = io.BytesIO()
    np.savez(npz_with_pickle, q=np.array([_Evil(folder)], dtype=object))
    zipped_pickle = io.BytesIO()
    with zipfile.ZipFile(zipped_pickle, "w") as z:
        z.writestr("archive/data.pkl", evil)  # the layout of torch.save
        z.writestr("__metadata__.npy", evil)
    good = Path(SHIPPED["x"]).read_bytes()
    return {
        "raw-pickle": evil,
        "npz-object-array": npz_with_pickle.getvalue(),
        "zip-of-pickles": zipped_pickle.getvalue(),
        "empty": b"",
        "random": bytes(np.random.default_rng(0).integers(0, 256, 4096, np.uint8)),
        "text": b"hello, I am a model\n",
        "truncated-half": good[: len(good) // 2],
        "truncated-header": good[:30],
        "npy-not-npz": _npy_bytes(),
        "foreign-npz": _npz_bytes({"q": np.zeros(3)}, None),
        "empty-metadata": _npz_bytes({}, {}),
        "metadata-list": _npz_raw_meta(b"[1, 2, 3]"),
        "metadata-not-utf8": _npz_raw_meta(b"\xff\xfe\xfd"),
        "metadata-not-json": _npz_raw_meta(b"{not json"),
        "newer-format": _npz_bytes(_tables(), _good_meta(format_version=99)),
        "format-version-text": _npz_bytes(_tables(), _good_meta(format_version="1")),
        "wrong-kind": _npz_bytes(_tables(), _good_meta(kind="dqn")),
        "unknown-algorithm": _npz_bytes(_tables(), _good_meta(algorithm="deep-sarsa")),
        "env-kwargs-list": _npz_bytes(_tables(), _good_meta(env_kwargs=[1, 2, 3])),
        "env-id-number": _npz_bytes(_tables(), _good_meta(env_id=7)),
        "seed-text": _npz_bytes(_tables(), _good_meta(seed="zero")),
        "config-list": _npz_bytes(_tables(), _good_meta(config=[0.1])),
        "config-unknown-key": _npz_bytes(_tables(), _good_meta(config={"beta": 1})),
        "config-bad-alpha": _npz_bytes(_tables(), _good_meta(config={"alpha": 7})),
        "no-config": _npz_bytes(_tables(), _good_meta(config="DROP")),
        "no-tables": _npz_bytes({"allowed": np.ones((16, 4), bool)}, _good_meta()),
        "tables-2d": _npz_bytes(
            {"tables": np.zeros((16, 4)), "allowed": np.ones((16, 4), bool)}, _good_meta()
        ),
        "mask-mismatch": _npz_bytes(
            {"tables": np.zeros((1, 16, 4)), "allowed": np.ones((15, 4), bool)}, _good_meta()
        ),
        "nan-tables": _npz_bytes(
            {"tables": np.full((1, 16, 4), np.nan), "allowed": np.ones((16, 4), bool)}, _good_meta()
        ),
        "inf-tables": _npz_bytes(
            {"tables": np.full((1, 16, 4), np.inf), "allowed": np.ones((16, 4), bool)}, _good_meta()
        ),
        "text-tables": _npz_bytes(
            {"tables": np.array(["a"]), "allowed": np.ones(1, bool)}, _good_meta()
        ),
        "double-q-one-table": _npz_bytes(_tables(), _good_meta(algorithm="double-q")),
        "safetensors-random-header": b"\x10\x00\x00\x00\x00\x00\x00\x00{not json at all}",
        "safetensors-huge-header": b"\xff\xff\xff\xff\xff\xff\xff\x7f{}",
        "safetensors-no-metadata": _safetensors_bytes(None),
        "safetensors-metadata-list": _safetensors_bytes('{"__metadata__": [1]}'),
        "safetensors-foreign": _safetensors_bytes(json.dumps({"format": "other"})),
    }


def _npy_bytes() -> bytes:
    buf = io.BytesIO()
    np.save(buf, np.zeros(3))
    return buf.getvalue()


def _npz_raw_meta(raw: bytes) -> bytes:
    buf = io.BytesIO()
    np.savez(buf, tables=np.zeros((1, 2, 2)), __metadata__=np.frombuffer(raw, np.uint8))
    return buf.getvalue()


def _safetensors_bytes(qlearn_meta: str | None) -> bytes:
    from safetensors.numpy import save

    meta = None if qlearn_meta is None else {"qlearn": qlearn_meta}
    return save({"w": np.zeros(2, np.float32)}, metadata=meta)


NAMES = sorted(_hostile(Path("/nonexistent")))
# Files in qlearn's format whose content only a model's loader can refuse.
STRUCTURALLY_SOUND = {
    "config-unknown-key",
    "config-bad-alpha",
    "no-config",
    "no-tables",
    "tables-2d",
    "mask-mismatch",
    "nan-tables",
    "inf-tables",
    "text-tables",
    "double-q-one-table",
    "unknown-algorithm",
}
LOADERS = {
    "TabularAgent.load": lambda p: qlearn.TabularAgent.load(p),
    "QLearning.load": lambda p: qlearn.QLearning.load(p),
    "tictactoe.load_model": lambda p: load_model(p),
    "load_npz": lambda p: load_npz(p, kind="tabular"),
    "DQN.load": lambda p: qlearn.DQN.load(p, device="cpu"),
    "load_safetensors": lambda p: load_safetensors(p, kind="dqn"),
    "LinearAgent.load": lambda p: qlearn.LinearAgent.load(p),
}


@pytest.mark.parametrize("loader", sorted(LOADERS))
@pytest.mark.parametrize("name", NAMES)
def test_a_hostile_file_is_refused_and_runs_no_code(name, loader, tmp_path):
    files = _hostile(tmp_path)
    suffix = ".safetensors" if "safetensors" in loader.lower() or loader == "DQN.load" else ".npz"
    path = tmp_path / f"{name}{suffix}"
    path.write_bytes(files[name])
    raw = loader.startswith("load_")  # the file layer: it checks the format, not the model
    try:
        LOADERS[loader](path)
    except ModelFileError as refused:
        assert str(path) in str(refused) and "\n" not in str(refused)
        assert "allow_pickle" not in str(refused)  # never an invitation to an unsafe load
    else:
        assert raw and name in STRUCTURALLY_SOUND, f"{loader} accepted {name}"
    assert not (tmp_path / MARKER).exists()


def test_the_marker_works_when_pickle_is_used(tmp_path):
    """A control: unpickling the evil payload does write the marker."""
    pickle.loads(pickle.dumps(_Evil(tmp_path)))
    assert (tmp_path / MARKER).exists()


def test_a_safetensors_file_given_to_the_tabular_loader_says_what_it_is(tmp_path):
    path = tmp_path / "m.npz"
    save_safetensors(path, {"w": np.zeros(2, np.float32)}, {"kind": "dqn"})
    with pytest.raises(ModelFileError, match="a safetensors file: a DQN model"):
        qlearn.TabularAgent.load(path)


def test_a_model_of_another_env_is_refused_where_it_is_used(tmp_path):
    agent = qlearn.QLearning()
    agent.fit("FrozenLake-v1", episodes=10, seed=0)
    with pytest.raises(UserError, match="one action per state"):
        qlearn.evaluate(agent, "taxi", episodes=2)


def test_a_cartpole_dqn_on_acrobot_says_so(tmp_path):
    agent = qlearn.DQN(learning_starts=10, batch_size=4)
    agent.fit("CartPole-v1", steps=30, seed=0, progress=False)
    with pytest.raises(UserError, match=r"trained on CartPole-v1 .* shape \(4,\).* \(6,\)"):
        agent.evaluate("Acrobot-v1", episodes=1)


def test_a_bad_device_at_load_is_the_callers_mistake_not_the_files(tmp_path):
    agent = qlearn.DQN(learning_starts=10, batch_size=4)
    agent.fit("CartPole-v1", steps=30, seed=0, progress=False)
    agent.save(tmp_path / "m.safetensors")
    with pytest.raises(UserError, match="unknown device 'banana'") as refused:
        qlearn.DQN.load(tmp_path / "m.safetensors", device="banana")
    assert not isinstance(refused.value, ModelFileError)


# ------------------------------------------------------------------ properties
@settings(
    max_examples=150, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(data=st.binary(max_size=2048))
def test_any_bytes_load_as_a_model_or_are_refused(data, tmp_path):
    for suffix, load in ((".npz", qlearn.TabularAgent.load), (".safetensors", load_safetensors)):
        path = tmp_path / f"x{suffix}"
        path.write_bytes(data)
        with pytest.raises(ModelFileError):
            load(path)


@settings(
    max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(
    meta=st.dictionaries(
        st.sampled_from(
            [
                "format",
                "format_version",
                "kind",
                "algorithm",
                "config",
                "env_id",
                "env_kwargs",
                "seed",
            ]
        ),
        st.one_of(st.none(), st.integers(-3, 3), st.text(max_size=5), st.lists(st.integers())),
    )
)
def test_any_metadata_loads_or_is_refused(meta, tmp_path):
    path = tmp_path / "m.npz"  # (hypothesis reuses tmp_path: each example writes it anew)
    path.write_bytes(_npz_bytes(_tables(), {"format": "qlearn", "format_version": 1, **meta}))
    try:
        qlearn.TabularAgent.load(path)
    except ModelFileError:
        pass


def _dyna_file(tmp_path: Path) -> Path:
    agent = qlearn.PrioritizedSweeping(planning_steps=5, gamma=0.95)
    agent.fit("dynamaze", episodes=3, seed=0)
    path = tmp_path / "dyna.npz"
    agent.save(path)
    return path


def _corrupt_models() -> dict[str, Callable[[dict], None]]:
    """Each a way to break a saved learned model's arrays (the file still an npz
    with good metadata): a missing array, a wrong shape or dtype, a value out of
    range, and arrays each in range that send a kernel astray together."""
    from qlearn.kernels.dyna import LearnedModel

    cases: dict[str, Callable[[dict], None]] = {}
    for name in LearnedModel._fields:
        key = f"model_{name}"
        cases[f"{name} missing"] = lambda a, k=key: a.pop(k)
        cases[f"{name} reshaped"] = lambda a, k=key: a.__setitem__(k, a[k].reshape(-1)[:-1])
        cases[f"{name} as text"] = lambda a, k=key: a.__setitem__(k, a[k].astype(str))
    for name in ("next_state", "seen", "actions", "pred_sa", "heap", "counters", "n_outcomes"):
        cases[f"{name} past its range"] = lambda a, k=f"model_{name}": a[k].flat.__setitem__(
            0, 10**9
        )
    for name in ("seen_at", "pred_head", "pred_next", "heap_pos", "counts", "starts"):
        cases[f"{name} negative"] = lambda a, k=f"model_{name}": a[k].flat.__setitem__(0, -7)
    cases["reward nan"] = lambda a: a["model_reward"].flat.__setitem__(0, np.nan)
    cases["priority inf"] = lambda a: a["model_priority"].flat.__setitem__(0, np.inf)

    def loop(a: dict) -> None:  # a predecessor list that points back at its own head
        head = int(a["model_pred_head"][a["model_pred_head"] >= 0][0])
        a["model_pred_next"][head] = head

    def zero_count(a: dict) -> None:
        a["model_counts"][np.flatnonzero(a["model_n_outcomes"])[0], 0] = 0

    def queue(a: dict) -> None:
        a["model_counters"][2] = 3  # three queued, the positions say otherwise

    def seen_twice(a: dict) -> None:
        a["model_seen"][1] = a["model_seen"][0]

    def listed_full(a: dict) -> None:  # a row said full whose flags say otherwise
        s = int(a["model_seen"][0])
        a["model_n_listed"][s] = a["model_actions"].shape[1]
        a["model_listed"][s * a["model_actions"].shape[1]] = False

    def unseen_listed(a: dict) -> None:
        unseen = np.flatnonzero(a["model_seen_at"] < 0)[0]
        a["model_n_listed"][unseen] = 1

    cases.update(
        {
            "a loop": loop,
            "counted 0": zero_count,
            "queue": queue,
            "seen twice": seen_twice,
            "listed full": listed_full,
            "unseen listed": unseen_listed,
        }
    )
    return cases


CORRUPT_MODELS = _corrupt_models()


@pytest.mark.parametrize("name", sorted(CORRUPT_MODELS))
def test_a_corrupt_learned_model_is_refused(name, tmp_path):
    path = _dyna_file(tmp_path)
    arrays, meta = load_npz(path, kind="tabular")
    arrays = {k: np.array(v) for k, v in arrays.items()}
    CORRUPT_MODELS[name](arrays)
    bad = tmp_path / "bad.npz"
    bad.write_bytes(_npz_bytes(arrays, meta))
    with pytest.raises(ModelFileError) as refused:
        qlearn.TabularAgent.load(bad)
    assert str(bad) in str(refused.value) and "\n" not in str(refused.value)
    back = qlearn.TabularAgent.load(path)  # the good file, as a control
    assert back.model.n_states > 0


def _linear_file(tmp_path: Path) -> Path:
    agent = qlearn.LinearQ(lam=0.5, hashed_size=512)
    agent.fit("MountainCar-v0", episodes=2, seed=0, progress=False)
    path = tmp_path / "car.npz"
    agent.save(path)
    return path


def _repeat_a_tile(a: dict) -> None:
    a["iht_keys"][1] = a["iht_keys"][0]


CORRUPT_LINEAR: dict[str, Callable[[dict], None]] = {
    "weights missing": lambda a: a.pop("weights"),
    "weights short": lambda a: a.__setitem__("weights", a["weights"][:-1]),
    "weights nan": lambda a: a["weights"].__setitem__(0, np.nan),
    "weights as ints": lambda a: a.__setitem__("weights", a["weights"].astype(np.int64)),
    "keys missing": lambda a: a.pop("iht_keys"),
    "keys too many": lambda a: a.__setitem__("iht_keys", np.zeros((600, 11), np.int64)),
    "keys as floats": lambda a: a.__setitem__("iht_keys", a["iht_keys"].astype(float)),
    "keys a tile repeated": _repeat_a_tile,
    "widths 0": lambda a: a["iht_widths"].__setitem__(0, 0),
    "widths past the key": lambda a: a["iht_widths"].__setitem__(0, 99),
    "widths short": lambda a: a.__setitem__("iht_widths", a["iht_widths"][:-1]),
}
CORRUPT_LINEAR_META: dict[str, Callable[[dict], None]] = {
    "no features": lambda m: m.pop("features"),
    "features text": lambda m: m.__setitem__("features", "tiles"),
    "features low above high": lambda m: m["features"].__setitem__("low", [9.0, 9.0]),
    "features tilings 0": lambda m: m["features"].__setitem__("tilings", 0),
    "n_actions 0": lambda m: m.__setitem__("n_actions", 0),
    "n_actions text": lambda m: m.__setitem__("n_actions", "3"),
    "algorithm unknown": lambda m: m.__setitem__("algorithm", "linear-magic"),
    "config lam 7": lambda m: m["config"].__setitem__("lam", 7),
}


@pytest.mark.parametrize("name", sorted(CORRUPT_LINEAR) + sorted(CORRUPT_LINEAR_META))
def test_a_corrupt_linear_model_is_refused(name, tmp_path):
    path = _linear_file(tmp_path)
    arrays, meta = load_npz(path, kind="linear")
    arrays = {k: np.array(v) for k, v in arrays.items()}
    if name in CORRUPT_LINEAR:
        CORRUPT_LINEAR[name](arrays)
    else:
        CORRUPT_LINEAR_META[name](meta)
    bad = tmp_path / "bad.npz"
    bad.write_bytes(_npz_bytes(arrays, meta))
    with pytest.raises(ModelFileError) as refused:
        qlearn.LinearAgent.load(bad)
    assert str(bad) in str(refused.value) and "\n" not in str(refused.value)
    assert qlearn.LinearAgent.load(path).weights is not None  # the good file, as a control
