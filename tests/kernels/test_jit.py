"""The kernels' compile step: numba's inliner with one copy of the callee's IR
(``kernels.jit.one_copy``) gives the same machine code as numba's own copy; and
their cache (``kernels.jit.KernelCache``): one folder whatever the tree, stamped with
every file of the package."""

import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
from numba import njit
from numba.core import inline_closurecall

from qlearn.kernels import jit
from qlearn.kernels.codes import Rule
from qlearn.kernels.engine import step_by_step
from qlearn.kernels.greedy import greedy_cache, refresh_all
from qlearn.kernels.pcg import pcg_state
from qlearn.kernels.rules import learn
from qlearn.kernels.schedule import ScheduleArgs
from qlearn.kernels.td import TDLearner, TDParams, td_learner

# Double Q-learning's step one at a time: the choice, the coin, the argmax and the
# update inlined, helpers inside helpers (a closure over the engine's units)
learn_step = step_by_step(td_learner(Rule.DOUBLE_Q)).step

_SYMBOL = re.compile(r"_ZN[\w$.]+|@\"[^\"]+\"|@[\w$.]+")


def _normalized(asm: str) -> list[str]:
    """The assembly's lines with every symbol named by its order of first use (two
    compiles of one function get different unique names, and a string holding one
    a different size)."""
    names: dict[str, str] = {}
    lines = []
    for line in asm.splitlines():
        line = _SYMBOL.sub(lambda m: names.setdefault(m.group(), f"sym{len(names)}"), line)
        if line.lstrip().startswith('.size\t".const.'):
            line = line.rsplit(",", 1)[0]
        if line.strip() and not line.lstrip().startswith((".file", ".ident", "#")):
            lines.append(line)
    return lines


def _learn_step_args():
    S, A = 4, 3
    Q = np.linspace(-1.0, 1.0, 2 * S * A).reshape(2, S * A)
    allowed = np.ones(S * A, bool)
    cache = greedy_cache(S, A)
    refresh_all(Q, np.uint64(A), allowed, True, cache)
    agent_st = pcg_state(np.random.default_rng(0))
    fixed = ScheduleArgs(0, 0.5, 0.5, 0.0)
    L = TDLearner(TDParams(fixed, fixed, 0.9, -10.0), Q, cache, allowed)
    return (L, A, 0, 1, 2, -1.0, 2, False, False, 0.5, 0.1, agent_st)


def _compile(one_copy: bool) -> list[str]:
    """``learn_step`` (every rule's unit inlined, helpers inside helpers) compiled
    afresh, without numba's cache."""
    kernel = njit(nogil=True, error_model="numpy", _nrt=False)(learn_step.py_func)
    args = _learn_step_args()
    if one_copy:
        with jit.one_copy_inlining():
            kernel(*args)
    else:
        kernel(*args)
    (signature,) = kernel.signatures
    return _normalized(kernel.inspect_asm(signature))


def test_the_one_copy_applies_to_the_installed_numba():
    # None would mean numba's method no longer has the text ONE_COPY replaces: check
    # whether numba now copies once itself, and update or drop the replacement.
    assert jit.one_copy() is not None


def test_the_numba_internals_kernels_jit_uses_are_where_it_expects():
    """kernels/jit.py is the one module that touches numba's internals (its cache's
    locator and implementation classes, a dispatcher's cache, the _nrt option, the
    inliner's method). A numba upgrade that moves one fails here, by name, instead of
    as a slow suite or a wrong cache."""
    import numba
    from numba.core import caching
    from numba.core.registry import CPUDispatcher

    missing = []
    for owner, name in [
        (caching, "_CacheLocator"),
        (caching, "CompileResultCacheImpl"),
        (caching, "FunctionCache"),
        (caching, "dumps"),
        (caching.CompileResultCacheImpl, "_locator_classes"),
        (caching.FunctionCache, "_impl_class"),
        (caching.FunctionCache, "_index_key"),
        (inline_closurecall.InlineWorker, "inline_ir"),
    ]:
        if not hasattr(owner, name):
            missing.append(f"{getattr(owner, '__name__', owner)}.{name}")
    for name in ("get_cache_path", "get_source_stamp", "get_disambiguator", "from_function"):
        if not hasattr(caching._CacheLocator, name):
            missing.append(f"_CacheLocator.{name}")
    assert not missing, f"numba {numba.__version__} moved: {', '.join(missing)}"
    kernel = learn_step
    assert isinstance(kernel, CPUDispatcher) and isinstance(kernel._cache, jit.KernelCache)
    assert kernel._cache._py_func is kernel.py_func  # what _index_key reads
    assert kernel.targetoptions.get("_nrt") is False  # the option numba still reads
    assert jit.one_copy() is not None


def test_one_copy_gives_the_same_machine_code():
    with_one_copy = _compile(True)
    assert inline_closurecall.InlineWorker.inline_ir is not jit.one_copy()  # put back
    assert with_one_copy == _compile(False)
    assert len(with_one_copy) > 500  # a real kernel, inlined


def test_the_kernels_compile_with_one_copy():
    # the compile step of every qlearn kernel and helper goes through it
    assert learn_step.compile.__name__ == "compile_with_one_copy"
    assert learn.compile.__name__ == "compile_with_one_copy"


KERNELS = Path(jit.__file__).parent

# A process that loads only the kernels package (it imports nothing of qlearn outside
# itself), calls one kernel, and prints numba's cache hits and misses for it.
_CALL_ONE_KERNEL = """
import sys, types
package = types.ModuleType("qlearn")
package.__path__ = [sys.argv[1]]
sys.modules["qlearn"] = package
from qlearn.kernels.schedule import value_at
from qlearn.kernels.codes import ScheduleKind
value_at((int(ScheduleKind.CONSTANT), 0.5, 0.5, 1.0), 3)
print(sum(value_at.stats.cache_hits.values()), sum(value_at.stats.cache_misses.values()))
"""


def _tree(root: Path) -> Path:
    """A copy of the kernels package at ``root``/qlearn/kernels."""
    shutil.copytree(
        KERNELS, root / "qlearn" / "kernels", ignore=shutil.ignore_patterns("__pycache__")
    )
    return root / "qlearn"


def _hits_and_misses(package: Path, cache: Path) -> tuple[int, int]:
    env = {**os.environ, "QLEARN_CACHE_DIR": str(cache)}
    out = subprocess.run(
        [sys.executable, "-c", _CALL_ONE_KERNEL, str(package)],
        capture_output=True, text=True, env=env, check=True,
    )  # fmt: skip
    hits, misses = out.stdout.split()
    return int(hits), int(misses)


def test_a_kernel_compiled_in_one_tree_loads_in_another_until_a_helper_changes(tmp_path):
    cache = tmp_path / "cache"
    first, second = _tree(tmp_path / "a"), _tree(tmp_path / "b")
    assert _hits_and_misses(first, cache) == (0, 1)  # compiled, into the cache
    assert _hits_and_misses(second, cache) == (1, 0)  # another path: loaded
    assert sorted(p.name for p in cache.iterdir() if p.suffix == ".nbi") == [
        f"schedule.value_at-20.py{sys.version_info[0]}{sys.version_info[1]}.nbi"
    ]
    with open(second / "kernels" / "pcg.py", "a") as f:  # a file value_at does not import
        f.write("# edited\n")
    assert _hits_and_misses(second, cache) == (0, 1)  # any edit to the package recompiles


def test_the_stamp_is_the_package_s_content_not_its_place(tmp_path):
    a, b = _tree(tmp_path / "a") / "kernels", _tree(tmp_path / "b") / "kernels"
    assert jit.kernels_stamp(a) == jit.kernels_stamp(b) == jit.kernels_stamp()
    (b / "rules.py").write_text((b / "rules.py").read_text() + "\n")
    assert jit.kernels_stamp(b) != jit.kernels_stamp(a)


def test_the_cache_folder_follows_the_environment(monkeypatch, tmp_path):
    monkeypatch.delenv("QLEARN_CACHE_DIR", raising=False)
    monkeypatch.setattr(jit.config, "CACHE_DIR", "")
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    assert jit.cache_folder() == tmp_path / "qlearn" / "numba"
    monkeypatch.setattr(jit.config, "CACHE_DIR", str(tmp_path / "numba"))
    assert jit.cache_folder() == tmp_path / "numba" / "qlearn"
    monkeypatch.setenv("QLEARN_CACHE_DIR", str(tmp_path / "mine"))
    assert jit.cache_folder() == tmp_path / "mine"


def test_a_folder_that_cannot_be_written_leaves_numba_s_own_cache(monkeypatch, tmp_path):
    blocked = tmp_path / "file"
    blocked.write_text("not a folder")
    monkeypatch.setenv("QLEARN_CACHE_DIR", str(blocked / "cache"))
    locator = jit.KernelCacheLocator.from_function(
        learn_step.py_func, learn_step.py_func.__code__.co_filename
    )
    assert locator is None
    cache = jit.KernelCache(learn_step.py_func)  # numba's in-tree locator instead
    assert cache._cache_path == str(KERNELS / "__pycache__")
