"""Save and load without pickle: a .npz of arrays plus JSON metadata, written atomically."""

from __future__ import annotations

import contextlib
import fcntl
import io
import json
import os
import re
import tempfile
import zipfile
import zlib
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray
from safetensors import SafetensorError
from safetensors.numpy import load as load_safetensors_bytes
from safetensors.numpy import save as save_safetensors_bytes

from qlearn._version import __version__
from qlearn.errors import ModelFileError, UserError

FORMAT = "qlearn"
FORMAT_VERSION = 1
_META_KEY = "__metadata__"
_SAFETENSORS_KEY = "qlearn"  # our entry in the safetensors header's __metadata__


_UMASK = os.umask(0o022)  # read once (reading it means setting it), then put back
os.umask(_UMASK)


_TEMP = re.compile(r"^\..+\.qlearn-(?P<pid>\d+)\.[^.]*\.tmp$")


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # someone else's process: alive
        return True
    return True


def _remove_stale_temporaries(folder: Path) -> None:
    """Remove the temporary files of qlearn writers in ``folder`` that are gone (killed
    mid-write): each temporary's name carries its writer's process id."""
    try:
        names = os.listdir(folder)
    except OSError:
        return
    for name in names:
        m = _TEMP.match(name)
        if m and int(m["pid"]) != os.getpid() and not _alive(int(m["pid"])):
            (folder / name).unlink(missing_ok=True)


def file_path(path: Any) -> Path:
    """``path`` as a Path, or a UserError naming what it is: the one check of every
    save and load.

    Example:
        >>> file_path("q.npz").name
        'q.npz'
        >>> file_path(None)
        Traceback (most recent call last):
        ...
        qlearn.errors.UserError: a file path must be a str or os.PathLike, got NoneType
    """
    if isinstance(path, bytes) or not isinstance(path, (str, os.PathLike)):
        raise UserError(f"a file path must be a str or os.PathLike, got {type(path).__name__}")
    if not os.fspath(path):
        raise UserError("a file path must not be empty")
    return Path(path)


def atomic_write_bytes(path: str | os.PathLike[str], data: bytes) -> None:
    """Write to a temporary file in the same folder, then rename over ``path``.

    A crash leaves either the old file or the new one, never half of one; the
    temporary a killed writer leaves is removed by the next save or load there.
    An OSError names ``path``, never the temporary.
    """
    path = file_path(path)
    _remove_stale_temporaries(path.parent)
    tmp: str | None = None
    try:
        fd, tmp = tempfile.mkstemp(
            prefix=f".{path.name}.qlearn-{os.getpid()}.", suffix=".tmp", dir=path.parent
        )
        os.fchmod(fd, 0o666 & ~_UMASK)  # as open() would make it, not mkstemp's 0600
        with os.fdopen(fd, "wb") as f:
            f.write(data)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException as e:
        if tmp is not None:
            Path(tmp).unlink(missing_ok=True)
        if isinstance(e, OSError) and e.errno is not None:  # name the caller's file
            raise type(e)(e.errno, e.strerror, str(path)) from None
        raise


def save_npz(
    path: str | os.PathLike[str], arrays: dict[str, NDArray[Any]], metadata: dict[str, Any]
) -> None:
    """Save arrays and JSON metadata as one .npz, atomically.

    Example:
        >>> import numpy as np, tempfile, os
        >>> p = os.path.join(tempfile.mkdtemp(), "m.npz")
        >>> save_npz(p, {"q": np.zeros((2, 2))}, {"kind": "demo"})
        >>> arrays, meta = load_npz(p, kind="demo")
        >>> arrays["q"].shape, meta["format_version"]
        ((2, 2), 1)
    """
    meta = _with_format(metadata)
    payload = {k: np.asarray(v) for k, v in arrays.items()}
    for k, v in payload.items():
        if v.dtype == object:
            raise TypeError(f"array {k!r} has dtype object, which cannot be saved without pickle")
    payload[_META_KEY] = np.frombuffer(json.dumps(meta).encode(), dtype=np.uint8)
    buf = io.BytesIO()
    np.savez_compressed(buf, **payload)  # type: ignore[arg-type]
    atomic_write_bytes(path, buf.getvalue())


def load_npz(
    path: str | os.PathLike[str], *, kind: str | None = None
) -> tuple[dict[str, NDArray[Any]], dict[str, Any]]:
    """Load what ``save_npz`` wrote; never unpickles. Refuses other files with a reason."""
    p = file_path(path)
    _remove_stale_temporaries(p.parent)
    if not p.is_file():
        raise ModelFileError(f"{p}: no such file")
    if not zipfile.is_zipfile(p):
        raise ModelFileError(f"{p}: not a qlearn model file ({_what_it_is(p)})")
    try:
        with np.load(p, allow_pickle=False) as npz:
            arrays = {k: npz[k] for k in npz.files}
    except (zipfile.BadZipFile, OSError, EOFError, KeyError, zlib.error) as e:
        raise ModelFileError(f"{p}: not a qlearn model file (corrupt .npz: {e})") from None
    except ValueError:  # numpy's words would invite an unsafe load: say what it is instead
        raise ModelFileError(
            f"{p}: not a qlearn model file (it holds object arrays, which only pickle can "
            "read; qlearn never writes them and never unpickles)"
        ) from None
    strays = sorted(k for k, v in arrays.items() if not isinstance(v, np.ndarray))
    if strays:
        raise ModelFileError(
            f"{p}: not a qlearn model file (members that are not arrays: {strays})"
        )
    raw = arrays.pop(_META_KEY, None)
    if raw is None or raw.dtype != np.uint8:
        raise ModelFileError(f"{p}: not a qlearn model file (no qlearn metadata)")
    try:
        meta = json.loads(raw.tobytes().decode())
    except (UnicodeDecodeError, json.JSONDecodeError):
        raise ModelFileError(f"{p}: corrupt qlearn model file (metadata is not JSON)") from None
    return arrays, _checked(p, meta, kind)


def _what_it_is(p: Path) -> str:
    """A guess at what a file that is not an .npz is, for the refusal."""
    head = p.read_bytes()[:16]
    if len(head) >= 9 and head[8:9] == b"{":
        return "a safetensors file: a DQN model, read with qlearn.DQN.load or qlearn eval"
    if head[:1] == b"\x80":
        return "a pickle, which qlearn never loads"
    if head[:6] == b"\x93NUMPY":
        return "a single .npy array, not an .npz archive"
    return "not an .npz archive"


def _with_format(metadata: dict[str, Any]) -> dict[str, Any]:
    meta = {"format": FORMAT, "format_version": FORMAT_VERSION, "qlearn_version": __version__}
    meta.update(metadata)
    return meta


def _checked(p: Path, meta: Any, kind: str | None) -> dict[str, Any]:
    """The metadata, if it is qlearn's, of a version this qlearn reads, of ``kind``."""
    if not isinstance(meta, dict) or meta.get("format") != FORMAT:
        raise ModelFileError(f"{p}: not a qlearn model file (foreign metadata)")
    version = meta.get("format_version")
    if not isinstance(version, int) or version < 1:
        raise ModelFileError(f"{p}: corrupt qlearn model file (format version {version!r})")
    if version > FORMAT_VERSION:
        raise ModelFileError(
            f"{p}: written by a newer qlearn (format {version}, this one reads up to "
            f"{FORMAT_VERSION}); upgrade qlearn to load it"
        )
    if kind is not None and meta.get("kind") != kind:
        raise ModelFileError(f"{p}: holds a {meta.get('kind')!r} model, not a {kind!r} one")
    for key, types in (
        ("env_id", (str, type(None))),
        ("env_kwargs", (dict, type(None))),
        ("seed", (int, type(None))),
        ("config", (dict, type(None))),
    ):
        if not isinstance(meta.get(key), types) or isinstance(meta.get(key), bool):
            raise ModelFileError(f"{p}: corrupt qlearn model file ({key} is {meta.get(key)!r})")
    return meta


def save_safetensors(
    path: str | os.PathLike[str], arrays: dict[str, NDArray[Any]], metadata: dict[str, Any]
) -> None:
    """Save arrays as safetensors with qlearn's JSON metadata in its header, atomically.

    Example:
        >>> import numpy as np, tempfile, os
        >>> p = os.path.join(tempfile.mkdtemp(), "w.safetensors")
        >>> save_safetensors(p, {"w": np.ones((2, 2), np.float32)}, {"kind": "demo"})
        >>> arrays, meta = load_safetensors(p, kind="demo")
        >>> arrays["w"].sum(), meta["format_version"]
        (np.float32(4.0), 1)
    """
    payload = {k: np.ascontiguousarray(v) for k, v in arrays.items()}
    atomic_write_bytes(
        path,
        save_safetensors_bytes(
            payload, metadata={_SAFETENSORS_KEY: json.dumps(_with_format(metadata))}
        ),
    )


def load_safetensors(
    path: str | os.PathLike[str], *, kind: str | None = None
) -> tuple[dict[str, NDArray[Any]], dict[str, Any]]:
    """Load what ``save_safetensors`` wrote (no pickle is involved in the format)."""
    p = file_path(path)
    _remove_stale_temporaries(p.parent)
    if not p.is_file():
        raise ModelFileError(f"{p}: no such file")
    if zipfile.is_zipfile(p):
        raise ModelFileError(
            f"{p}: not a DQN model file (an .npz archive: a tabular model, read with "
            "qlearn.TabularAgent.load or qlearn eval)"
        )
    data = p.read_bytes()
    try:
        n = int.from_bytes(data[:8], "little")
        header = json.loads(data[8 : 8 + n].decode()) if 0 < n <= len(data) - 8 else None
        arrays = load_safetensors_bytes(data)
    except (SafetensorError, UnicodeDecodeError, json.JSONDecodeError, ValueError) as e:
        raise ModelFileError(
            f"{p}: not a qlearn model file (corrupt or not safetensors: {e})"
        ) from None
    extra = header.get("__metadata__") if isinstance(header, dict) else None
    raw = extra.get(_SAFETENSORS_KEY) if isinstance(extra, dict) else None
    if not isinstance(raw, str):
        raise ModelFileError(f"{p}: not a qlearn model file (no qlearn metadata)")
    try:
        meta = json.loads(raw)
    except json.JSONDecodeError:
        raise ModelFileError(f"{p}: corrupt qlearn model file (metadata is not JSON)") from None
    return arrays, _checked(p, meta, kind)


@contextlib.contextmanager
def folder_lock(folder: str | os.PathLike[str], what: str = "run folder") -> Iterator[None]:
    """Make ``folder`` if needed and hold it for one writer: a second holder gets a
    UserError naming it. A folder this call made is removed again if the work
    fails before putting anything in it.

    The lock is the operating system's (``flock`` on ``folder/.lock``), so it goes
    with the process that held it, however that process ends.
    """
    made = not Path(folder).exists()
    Path(folder).mkdir(parents=True, exist_ok=True)
    try:
        with _flock(Path(folder), what):
            yield
    except BaseException:
        if made and [p.name for p in Path(folder).iterdir()] == [".lock"]:
            (Path(folder) / ".lock").unlink()
            Path(folder).rmdir()
        raise


@contextlib.contextmanager
def _flock(folder: Path, what: str) -> Iterator[None]:
    path = folder / ".lock"
    try:
        fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o644)
    except OSError as e:
        raise type(e)(e.errno, e.strerror, str(folder)) from None
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            raise UserError(
                f"{what} {folder} is in use by another run; wait for it or give another folder"
            ) from None
        os.ftruncate(fd, 0)
        os.write(fd, f"{os.getpid()}\n".encode())
        yield
    finally:
        os.close(fd)


Q_TABLE_FORMAT = "qlearn-q-table"  # TabularAgent.to_json's "format"


def load_q_table(path: str | os.PathLike[str]) -> tuple[NDArray[np.float64], dict[str, Any]]:
    """Read a Q-table exported as JSON (``TabularAgent.export_json``): the table, equal
    to the agent's bit for bit, and the rest of the file. Nothing but JSON is parsed.

    Parameters
    ----------
    path : str or PathLike
        The .json file.

    Returns
    -------
    tuple
        The (S, A) table of float64, and the file's other keys.

    Raises
    ------
    ModelFileError
        A missing or unreadable file, not JSON, not a qlearn Q-table, or a table of
        another shape than it says or with values that are not finite numbers.

    Examples
    --------
    >>> load_q_table("missing.json")
    Traceback (most recent call last):
    ...
    qlearn.errors.ModelFileError: missing.json: no such file
    """
    p = Path(path)
    if not p.is_file():
        raise ModelFileError(f"{path}: {'a folder, not a file' if p.is_dir() else 'no such file'}")
    try:
        data = json.loads(p.read_bytes())
    except (OSError, UnicodeDecodeError, ValueError, RecursionError) as e:
        raise ModelFileError(f"{path}: not a JSON Q-table ({type(e).__name__})") from None
    if not isinstance(data, dict) or data.get("format") != Q_TABLE_FORMAT:
        raise ModelFileError(f"{path}: not a qlearn Q-table (no format {Q_TABLE_FORMAT!r})")
    try:
        q = np.array(data["q"], dtype=np.float64)
        shape = (int(data["n_states"]), int(data["n_actions"]))
    except (KeyError, TypeError, ValueError) as e:
        raise ModelFileError(f"{path}: corrupt Q-table ({type(e).__name__}: {e})") from None
    if q.shape != shape or not np.isfinite(q).all():
        raise ModelFileError(
            f"{path}: corrupt Q-table (a table of shape {q.shape} where the file says "
            f"{shape}, or values that are not finite)"
        )
    return q, {k: v for k, v in data.items() if k != "q"}
