"""The one set of numba options every kernel is compiled with, the index type they
all use, where their machine code is cached, and a faster copy of the IR that
numba's inliner makes while they compile.

This is the one module that touches numba's internals (its cache's locator and
implementation classes, a dispatcher's ``_cache``, the cache's ``_index_key``, the
``_nrt`` option, the inliner's ``inline_ir``): numba has no public way to put the
cache outside the source tree, stamp it with the package, key a closure's compiled
cells by name, or skip the copies that made compiling slow.
tests/kernels/test_jit.py names each one and fails loudly when an upgrade moves it."""

from __future__ import annotations

import contextlib
import functools
import hashlib
import inspect
import marshal
import os
import textwrap
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import numpy as np
from numba import njit
from numba.core import caching, config
from numba.core.compiler_lock import global_compiler_lock
from numba.core.registry import CPUDispatcher as Dispatcher

# nogil: independent runs go in parallel on threads.
# error_model="numpy": no division checks that would block inlining.
# _nrt=False: no reference counting. The kernels allocate nothing, and with it
# every array handed to a helper cost an atomic increment and decrement, more
# than half the time of a Taxi step.
# (Caching: each dispatcher gets KernelCache below, not numba's cache=True.)
_OPTIONS: dict[str, Any] = {"nogil": True, "error_model": "numpy", "_nrt": False}

KERNELS = Path(__file__).resolve().parent  # this package: every kernel and helper


def cache_folder() -> Path:
    """Where the kernels' machine code is cached: ``$QLEARN_CACHE_DIR``, else
    ``$NUMBA_CACHE_DIR/qlearn``, else ``$XDG_CACHE_HOME/qlearn/numba`` (by default
    ``~/.cache/qlearn/numba``).

    Examples
    --------
    >>> import os
    >>> os.environ["QLEARN_CACHE_DIR"] = "/tmp/kernels"
    >>> str(cache_folder())
    '/tmp/kernels'
    >>> del os.environ["QLEARN_CACHE_DIR"]
    """
    if os.environ.get("QLEARN_CACHE_DIR"):
        return Path(os.environ["QLEARN_CACHE_DIR"])
    numba_folder = getattr(config, "CACHE_DIR", "")  # NUMBA_CACHE_DIR, read by numba
    if numba_folder:
        return Path(numba_folder) / "qlearn"
    base = os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache"
    return Path(base) / "qlearn" / "numba"


def kernels_stamp(folder: Path = KERNELS) -> str:
    """One hash of every source file of the kernels package (or of ``folder``).

    A kernel inlines helpers from other files (``rules.py``, ``greedy.py``, ...);
    numba's own stamp is its file's alone, so an edited helper left a stale kernel
    in the cache. With this stamp any edit to the package recompiles every kernel.
    The package's own is computed once a process.

    Examples
    --------
    >>> len(kernels_stamp())
    64
    """
    return _own_stamp() if folder == KERNELS else _hash_of(folder)


def _hash_of(folder: Path) -> str:
    digest = hashlib.sha256()
    for path in sorted(folder.glob("*.py")):
        digest.update(path.name.encode() + b"\0" + path.read_bytes() + b"\0")
    return digest.hexdigest()


@functools.cache
def _own_stamp() -> str:
    return _hash_of(KERNELS)


class KernelCacheLocator(caching._CacheLocator):
    """numba's cache locator for qlearn's kernels: one folder outside the source tree
    (``cache_folder``), the same whatever path the package lies at, so a second
    clone or a new virtual environment of the same source loads the machine code
    the first compiled; stamped with ``kernels_stamp``. numba's own index still
    keys each entry by signature, CPU, bytecode, closure and numba version."""

    def __init__(self, py_func: Callable[..., Any], folder: Path) -> None:
        self._lineno = py_func.__code__.co_firstlineno
        self._folder = folder
        # A kernel made per rule and layout is one function with several closures:
        # each gets its own index file (numba's would be one for all of them, and two
        # processes compiling two of them at once each rewrote it without the other's).
        self._closure = ""
        if py_func.__closure__ is not None:
            self._closure = "-" + hashlib.sha256(closure_key(py_func)).hexdigest()[:12]

    def get_cache_path(self) -> str:
        return str(self._folder)

    def get_source_stamp(self) -> str:
        return kernels_stamp()

    def get_disambiguator(self) -> str:
        return f"{self._lineno}{self._closure}"

    @classmethod
    def from_function(cls, py_func: Callable[..., Any], py_file: str) -> Any:
        if Path(py_file).resolve().parent != KERNELS:
            return None  # not a kernel of this package: numba's locators decide
        locator = cls(py_func, cache_folder())
        try:
            locator.ensure_cache_path()
        except OSError:  # not writable: numba's own locators (the source tree's)
            return None
        return locator


class _KernelCacheImpl(caching.CompileResultCacheImpl):
    _locator_classes = [KernelCacheLocator, *caching.CompileResultCacheImpl._locator_classes]


class KernelCache(caching.FunctionCache):
    """numba's function cache, located by ``KernelCacheLocator`` first, its entries
    keyed as numba keys them but with the closure's cells by ``closure_key``."""

    _impl_class = _KernelCacheImpl

    def _index_key(self, sig: Any, codegen: Any) -> Any:
        def sha(data: bytes) -> str:
            return hashlib.sha256(data).hexdigest()

        code = self._py_func.__code__.co_code
        return (sig, codegen.magic_tuple(), (sha(code), sha(closure_key(self._py_func))))


def closure_key(func: Callable[..., Any]) -> bytes:
    """The cells of ``func``'s closure as bytes that name the same kernel in every
    process. numba pickles the cells, and a compiled function (the engine's world and
    learner units, ``kernels.engine``) pickles with an id made afresh each process:
    every load would miss. Here a compiled function is its module, name, code (a
    learner defined outside the package, which the stamp does not cover, is
    compiled again when it changes) and, in turn, its own closure's key.

    Examples
    --------
    >>> def make(k):
    ...     def f():
    ...         return k
    ...     return f
    >>> closure_key(make(1)) == closure_key(make(1)) != closure_key(make(2))
    True
    """
    if func.__closure__ is None:
        return b""
    return caching.dumps(tuple(_stable(cell.cell_contents) for cell in func.__closure__))


def _placeless(code: Any) -> Any:
    """``code`` without the path of its file (a code object holds it, and its nested
    ones too): a second clone at another path loads what the first compiled."""
    consts = tuple(_placeless(c) if isinstance(c, type(code)) else c for c in code.co_consts)
    return code.replace(co_filename="", co_consts=consts)


def _stable(value: Any) -> Any:
    if isinstance(value, Dispatcher):
        # its code too: the stamp covers only this package, a learner may come from outside
        f = value.py_func
        code = hashlib.sha256(marshal.dumps(_placeless(f.__code__))).hexdigest()
        return ("compiled", f.__module__, f.__qualname__, code, closure_key(f))
    if type(value) is tuple:
        return tuple(_stable(v) for v in value)
    return value


U = np.uint64  # the kernels' index type: unsigned, so no wrap-around code on each access

# numba's InlineWorker.inline_ir copies the callee's IR before it splices it in, block
# by block, each block with a deepcopy of its own: every block copies the function's
# whole scope (each variable) again, so a copy costs blocks x variables (numba issue
# 8989). The kernels inline helpers inside helpers, and that copy was half the time of
# compiling one (Taxi's Q-learning kernel: 15 s, 6 s with one copy). ONE_COPY is the
# same method copying all the blocks with one deepcopy: the scope once, shared by the
# blocks as in the IR it copies. The machine code is the same (tests/kernels/
# test_jit.py). It is used only while a qlearn kernel compiles, and only where numba's
# method has the text it replaces (else None: numba's own copy, slower, as correct).
_PER_BLOCK_COPY = """\
        kernel_copy.blocks = {}
        for block_label, block in the_ir.blocks.items():
            new_block = copy.deepcopy(the_ir.blocks[block_label])
            kernel_copy.blocks[block_label] = new_block
"""
_ONE_COPY = "        kernel_copy.blocks = copy.deepcopy(the_ir.blocks)\n"


@functools.cache
def one_copy() -> Callable[..., Any] | None:
    """``ONE_COPY``: numba's ``InlineWorker.inline_ir`` with one deepcopy, made at the
    first compile (numba's inliner module is 0.4 s of a start-up that only loads
    kernels from the cache); None where numba's method differs."""
    import numba.core.inline_closurecall as inline_closurecall  # at the first compile

    numba_method = inline_closurecall.InlineWorker.inline_ir
    try:
        source = textwrap.dedent(inspect.getsource(numba_method))
    except (OSError, TypeError):  # no source shipped
        return None
    if source.count(_PER_BLOCK_COPY) != 1:
        return None
    namespace: dict[str, Any] = {}
    code = compile(source.replace(_PER_BLOCK_COPY, _ONE_COPY), inline_closurecall.__file__, "exec")
    exec(code, vars(inline_closurecall), namespace)
    method: Callable[..., Any] = namespace["inline_ir"]
    return method


@contextlib.contextmanager
def one_copy_inlining() -> Iterator[None]:
    """While inside: numba's inliner copies IR with ``ONE_COPY``. Held under numba's
    compiler lock (re-entrant), so no other thread compiles with it meanwhile."""
    method = one_copy()
    if method is None:
        yield
        return
    import numba.core.inline_closurecall as inline_closurecall

    with global_compiler_lock:
        numba_method = inline_closurecall.InlineWorker.inline_ir
        inline_closurecall.InlineWorker.inline_ir = method  # type: ignore[method-assign]
        try:
            yield
        finally:
            inline_closurecall.InlineWorker.inline_ir = numba_method  # type: ignore[method-assign]


def _compiling_with_one_copy(dispatcher: Any) -> Any:
    """The dispatcher, its compile step (first call, nested calls, explicit compile)
    wrapped in ``one_copy_inlining``."""
    numba_compile = dispatcher.compile

    def compile_with_one_copy(sig: Any) -> Any:
        with one_copy_inlining():
            return numba_compile(sig)

    dispatcher.compile = compile_with_one_copy
    return dispatcher


def _cached(dispatcher: Any) -> Any:
    """The dispatcher with ``KernelCache``: a second process loads the machine code
    instead of compiling again (numba's ``enable_caching`` with our cache)."""
    dispatcher._cache = KernelCache(dispatcher.py_func)
    return dispatcher


def jit(func: Callable[..., Any]) -> Any:
    """A kernel: ``numba.njit`` with the options above, cached."""
    return _compiling_with_one_copy(_cached(njit(**_OPTIONS)(func)))


def inline(func: Callable[..., Any]) -> Any:
    """A small helper, inlined by numba itself into the kernel that calls it, so LLVM
    sees one loop (compiled and cached on its own where Python calls it)."""
    return _compiling_with_one_copy(_cached(njit(**_OPTIONS, inline="always")(func)))
