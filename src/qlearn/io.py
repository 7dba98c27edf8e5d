"""Save and load without pickle: a .npz of arrays plus JSON metadata, written atomically."""

from __future__ import annotations

import contextlib
import contextvars
import errno
import fcntl
import io
import json
import os
import re
import stat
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

    Examples
    --------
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


_REPLACING_MODELS: contextvars.ContextVar[bool] = contextvars.ContextVar(
    "qlearn_replacing_models", default=False
)


@contextlib.contextmanager
def replacing_models() -> Iterator[None]:
    """Within this block a write may replace a qlearn model file with another kind of
    output (a plot, ONNX, JSON, a model of another kind): what ``--force`` does at the
    command line. Outside it such a write is refused (``output_target``).

    Examples
    --------
    >>> import numpy as np, tempfile, os
    >>> p = os.path.join(tempfile.mkdtemp(), "m.npz")
    >>> save_npz(p, {"q": np.zeros(1)}, {"kind": "tabular"})
    >>> atomic_write_bytes(p, b"a plot")
    Traceback (most recent call last):
    ...
    qlearn.errors.UserError: ...m.npz holds a qlearn tabular model; write within ...
    >>> with replacing_models():
    ...     atomic_write_bytes(p, b"a plot")
    """
    token = _REPLACING_MODELS.set(True)
    try:
        yield
    finally:
        _REPLACING_MODELS.reset(token)


_NOT_REGULAR = (
    (stat.S_ISDIR, "a folder"),
    (stat.S_ISCHR, "a character device"),
    (stat.S_ISBLK, "a block device"),
    (stat.S_ISFIFO, "a FIFO"),
    (stat.S_ISSOCK, "a socket"),
)


def output_target(path: Any, *, model: str | None = None, what: str = "") -> Path:
    """The regular file a write to ``path`` makes or replaces, or a one-line UserError:
    the one rule of every output qlearn writes.

    - An existing path that is not a regular file (a folder, a device, a FIFO, a
      socket) is refused: a write never replaces what it did not make.
    - A symlink is written through: the target is the file it points to, written
      atomically beside it (a loop of links is refused).
    - An existing qlearn model file is replaced only by a model of its own kind
      (``model``, the kind being written; None for a plot, ONNX, JSON, CSV), or within
      ``replacing_models()`` (``--force``).

    Parameters
    ----------
    path : str or PathLike
        Where the output goes.
    model : str, optional
        The kind of qlearn model being written (``"tabular"``, ``"dqn"``, ...).
    what : str, optional
        How the caller names the path in a message (``"--plot"``).

    Returns
    -------
    Path
        The file that will be written.

    Raises
    ------
    UserError
        A path of another kind than a regular file, a loop of links, a model file
        that this write would replace.

    Examples
    --------
    >>> output_target("/dev/null", what="--plot")
    Traceback (most recent call last):
    ...
    qlearn.errors.UserError: --plot /dev/null is a character device, not a regular file; ...
    >>> output_target("figure.png").name
    'figure.png'
    """
    p = file_path(path)
    named = f"{what} {p}" if what else str(p)
    target = Path(os.path.realpath(p))
    try:
        st = os.stat(p)
    except FileNotFoundError:
        return target  # nothing there (or a dangling link: its target is made)
    except OSError as e:
        if e.errno == errno.ELOOP:
            raise UserError(f"{named} is a loop of symbolic links; give a file name") from None
        raise type(e)(e.errno, e.strerror, str(p)) from None
    for test, kind in _NOT_REGULAR:
        if test(st.st_mode):
            raise UserError(f"{named} is {kind}, not a regular file; give a file name")
    held = model_kind(target)
    if held is not None and held != model and not _REPLACING_MODELS.get():
        instead = f"a {model} model" if model else "this output"
        how = "pass --force" if what else "write within qlearn.io.replacing_models()"
        raise UserError(f"{named} holds a qlearn {held} model; {how} to replace it with {instead}")
    return target


def model_kind(path: str | os.PathLike[str]) -> str | None:
    """The kind of qlearn model the file at ``path`` holds (``"tabular"``, ``"dqn"``,
    ...), or None where it is no qlearn model file. Reads the metadata only; never
    unpickles.

    Examples
    --------
    >>> model_kind("no-such-file.npz") is None
    True
    """
    try:
        with open(path, "rb") as f:
            head = f.read(8)
            if head[:4] == b"PK\x03\x04":
                f.seek(0)
                with zipfile.ZipFile(f) as z, z.open(_META_KEY + ".npy") as member:
                    raw = np.lib.format.read_array(member, allow_pickle=False)
                meta = json.loads(raw.tobytes().decode())
            else:
                n = int.from_bytes(head, "little")
                if not 0 < n <= 100_000_000:
                    return None
                header = json.loads(f.read(n).decode())
                meta = json.loads(header["__metadata__"][_SAFETENSORS_KEY])
    except (OSError, ValueError, KeyError, TypeError, zipfile.BadZipFile, zlib.error):
        return None
    if not isinstance(meta, dict) or meta.get("format") != FORMAT:
        return None
    return _kind_of(meta)  # (no kind: no model qlearn reads)


def atomic_write_bytes(
    path: str | os.PathLike[str], data: bytes, *, model: str | None = None
) -> None:
    """Write to a temporary file beside the target, then rename it over the target.

    The target is ``output_target(path, model=model)``: a device, FIFO, socket or
    folder is refused, a symlink written through, a qlearn model of another kind
    kept. A crash leaves either the old file or the new one, never half of one; the
    temporary a killed writer leaves is removed by the next save or load there. An
    OSError names ``path``, never the temporary.
    """
    path = file_path(path)
    target = output_target(path, model=model)
    _remove_stale_temporaries(target.parent)
    tmp: str | None = None
    try:
        fd, tmp = tempfile.mkstemp(
            prefix=f".{target.name}.qlearn-{os.getpid()}.", suffix=".tmp", dir=target.parent
        )
        os.fchmod(fd, 0o666 & ~_UMASK)  # as open() would make it, not mkstemp's 0600
        with os.fdopen(fd, "wb") as f:
            f.write(data)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, target)
    except BaseException as e:
        if tmp is not None:
            Path(tmp).unlink(missing_ok=True)
        if isinstance(e, OSError) and e.errno is not None:  # name the caller's file
            raise type(e)(e.errno, e.strerror, str(path)) from None
        raise


def check_writable(path: Any, *, model: str | None = None, what: str = "") -> Path:
    """``output_target``, and then a real try: a temporary file made and removed in the
    target's folder, so that a place qlearn cannot write (a missing or read-only
    folder, /proc, a full disk's inode table) is refused before any work, not after.

    Examples
    --------
    >>> check_writable("/proc/x.png", what="--plot")
    Traceback (most recent call last):
    ...
    qlearn.errors.UserError: --plot /proc/x.png: cannot write in /proc (...)
    """
    target = output_target(path, model=model, what=what)
    named = f"{what} {path}" if what else str(path)
    folder = target.parent
    if not folder.is_dir():  # named as given, unless a link led elsewhere
        given = Path(path).parent if not os.path.islink(path) else folder
        raise UserError(f"{named}: the folder {given} does not exist")
    try:
        fd, probe = tempfile.mkstemp(prefix=".qlearn-probe-", suffix=".tmp", dir=folder)
    except OSError as e:
        raise UserError(f"{named}: cannot write in {folder} ({e.strerror})") from None
    os.close(fd)
    os.unlink(probe)
    return target


def save_npz(
    path: str | os.PathLike[str], arrays: dict[str, NDArray[Any]], metadata: dict[str, Any]
) -> None:
    """Save arrays and JSON metadata as one .npz, atomically.

    Examples
    --------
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
    atomic_write_bytes(path, buf.getvalue(), model=_kind_of(meta))


def load_npz(
    path: str | os.PathLike[str], *, kind: str | None = None
) -> tuple[dict[str, NDArray[Any]], dict[str, Any]]:
    """Load what ``save_npz`` wrote; never unpickles. Refuses other files with a reason."""
    p = file_path(path)
    _remove_stale_temporaries(p.parent)
    if not p.is_file():
        raise ModelFileError(f"{p}: {_not_a_file(p)}")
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


def _not_a_file(p: Path) -> str:
    """Why ``p`` cannot be read as a file, in a few words."""
    try:
        st = os.stat(p)
    except FileNotFoundError:
        return "no such file"
    except OSError as e:
        return "a loop of symbolic links" if e.errno == errno.ELOOP else str(e.strerror)
    kinds = [kind for test, kind in _NOT_REGULAR if test(st.st_mode)]
    return f"{kinds[0] if kinds else 'not a regular file'}, not a model file"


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


def _kind_of(meta: dict[str, Any]) -> str | None:
    kind = meta.get("kind")
    return kind if isinstance(kind, str) else None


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

    Examples
    --------
    >>> import numpy as np, tempfile, os
    >>> p = os.path.join(tempfile.mkdtemp(), "w.safetensors")
    >>> save_safetensors(p, {"w": np.ones((2, 2), np.float32)}, {"kind": "demo"})
    >>> arrays, meta = load_safetensors(p, kind="demo")
    >>> arrays["w"].sum(), meta["format_version"]
    (np.float32(4.0), 1)
    """
    payload = {k: np.ascontiguousarray(v) for k, v in arrays.items()}
    meta = _with_format(metadata)
    atomic_write_bytes(
        path,
        save_safetensors_bytes(payload, metadata={_SAFETENSORS_KEY: json.dumps(meta)}),
        model=_kind_of(meta),
    )


def load_safetensors(
    path: str | os.PathLike[str], *, kind: str | None = None
) -> tuple[dict[str, NDArray[Any]], dict[str, Any]]:
    """Load what ``save_safetensors`` wrote (no pickle is involved in the format)."""
    p = file_path(path)
    _remove_stale_temporaries(p.parent)
    if not p.is_file():
        raise ModelFileError(f"{p}: {_not_a_file(p)}")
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
    UserError naming it. A folder this call made (with those above it that it made) is
    removed again if the work fails before putting anything in it.

    The lock is the operating system's (``flock`` on ``folder/.lock``), so it goes
    with the process that held it, however that process ends.
    """
    made = [p for p in (Path(folder), *Path(folder).parents) if not p.exists()]
    Path(folder).mkdir(parents=True, exist_ok=True)
    try:
        with _flock(Path(folder), what):
            yield
    except BaseException:
        if made and [p.name for p in Path(folder).iterdir()] == [".lock"]:
            (Path(folder) / ".lock").unlink()
            for p in made:  # the folder and each above it this call made (runs/...)
                with contextlib.suppress(OSError):
                    p.rmdir()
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
