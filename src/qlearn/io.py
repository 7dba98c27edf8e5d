"""Save and load without pickle: a .npz of arrays plus JSON metadata, written atomically."""

from __future__ import annotations

import io
import json
import os
import tempfile
import zipfile
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray
from safetensors import SafetensorError
from safetensors.numpy import load as load_safetensors_bytes
from safetensors.numpy import save as save_safetensors_bytes

from qlearn._version import __version__
from qlearn.errors import ModelFileError

FORMAT = "qlearn"
FORMAT_VERSION = 1
_META_KEY = "__metadata__"
_SAFETENSORS_KEY = "qlearn"  # our entry in the safetensors header's __metadata__


_UMASK = os.umask(0o022)  # read once (reading it means setting it), then put back
os.umask(_UMASK)


def atomic_write_bytes(path: str | os.PathLike[str], data: bytes) -> None:
    """Write to a temporary file in the same folder, then rename over ``path``.

    A crash leaves either the old file or the new one, never half of one.
    """
    path = Path(path)
    try:
        fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    except OSError as e:  # name the file the caller asked for, not our temporary one
        raise type(e)(e.errno, e.strerror, str(path)) from None
    try:
        os.fchmod(fd, 0o666 & ~_UMASK)  # as open() would make it, not mkstemp's 0600
        with os.fdopen(fd, "wb") as f:
            f.write(data)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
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
    p = Path(path)
    if not p.is_file():
        raise ModelFileError(f"{p}: no such file")
    try:
        with np.load(p, allow_pickle=False) as npz:
            arrays = {k: npz[k] for k in npz.files}
    except (zipfile.BadZipFile, OSError, EOFError, KeyError) as e:
        raise ModelFileError(f"{p}: not a qlearn model file (corrupt or not .npz: {e})") from None
    except ValueError as e:
        raise ModelFileError(f"{p}: not a qlearn model file ({e})") from None
    raw = arrays.pop(_META_KEY, None)
    if raw is None or raw.dtype != np.uint8:
        raise ModelFileError(f"{p}: not a qlearn model file (no qlearn metadata)")
    try:
        meta = json.loads(raw.tobytes().decode())
    except (UnicodeDecodeError, json.JSONDecodeError):
        raise ModelFileError(f"{p}: corrupt qlearn model file (metadata is not JSON)") from None
    return arrays, _checked(p, meta, kind)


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
    p = Path(path)
    if not p.is_file():
        raise ModelFileError(f"{p}: no such file")
    data = p.read_bytes()
    try:
        n = int.from_bytes(data[:8], "little")
        header = json.loads(data[8 : 8 + n].decode()) if 0 < n <= len(data) - 8 else None
        arrays = load_safetensors_bytes(data)
    except (SafetensorError, UnicodeDecodeError, json.JSONDecodeError, ValueError) as e:
        raise ModelFileError(
            f"{p}: not a qlearn model file (corrupt or not safetensors: {e})"
        ) from None
    raw = (
        (header or {}).get("__metadata__", {}).get(_SAFETENSORS_KEY)
        if isinstance(header, dict)
        else None
    )
    if raw is None:
        raise ModelFileError(f"{p}: not a qlearn model file (no qlearn metadata)")
    try:
        meta = json.loads(raw)
    except json.JSONDecodeError:
        raise ModelFileError(f"{p}: corrupt qlearn model file (metadata is not JSON)") from None
    return arrays, _checked(p, meta, kind)
