import os
import subprocess
import sys
import time
from pathlib import Path

import pytest

import qlearn

sys.path.insert(0, str(Path(__file__).parent))

# One thread of torch (and of OpenMP's BLAS) a pytest-xdist worker, one worker a
# core: a batch of DQN seeds takes torch's own thread count, every core, and two
# workers of two threads each on two cores fight (a batch test took 34 s, 5.7 alone).
# Set before any test imports torch; the processes tests start inherit it.
if os.environ.get("PYTEST_XDIST_WORKER"):
    os.environ.setdefault("OMP_NUM_THREADS", "1")


def pytest_configure(config):
    """Under pytest-xdist, before its workers start: the kernels the suite uses compiled
    into numba's on-disk cache by as many processes as there are workers, each a share
    (tests/warm_kernels.py). A fresh clone then compiles each kernel once, all cores
    busy, instead of two workers compiling the same kernel at the same moment."""
    n = getattr(config.option, "numprocesses", None)
    if hasattr(config, "workerinput") or not n:
        return
    parts = (os.cpu_count() or 1) if n in ("auto", "logical") else int(n)
    script = Path(__file__).parent / "warm_kernels.py"
    t0 = time.perf_counter()
    procs = [
        subprocess.Popen(
            [sys.executable, str(script), str(i), str(parts)],
            stdout=subprocess.DEVNULL,
            stderr=subprocess.PIPE,
            text=True,
        )
        for i in range(parts)
    ]
    failed = [p.communicate()[1] for p in procs if p.wait() != 0]
    took = time.perf_counter() - t0
    print(f"kernels warmed in {took:.0f} s by {parts} processes", file=sys.stderr)
    for err in failed:  # the tests that need those kernels compile them, and say why not
        print(f"warming the kernels failed:\n{err[-2000:]}", file=sys.stderr)


# Tests that take tens of seconds each (trained networks, the README's commands, the
# biggest models): started first, so that no worker is left with one of them while
# the others are done.
COSTLY = (
    "tests/test_wheel.py::",
    "tests/test_readme.py::",
    "tests/docs/test_site.py::test_a_bash_block",
    "tests/docs/test_json_keys.py::",
    "tests/agents/test_dqn.py::",
    "tests/agents/test_dqn_batched.py::test_alone_and_batched",
    "tests/apps/traffic/test_corridor.py::",
    "tests/cli/test_cli.py::test_train_dqn",
    "tests/cli/test_cli.py::test_plan",
    "tests/kernels/test_td.py::test_more_actions",
    "tests/kernels/test_pcg.py::test_kernel_draws",
    "tests/sweep/test_sweep.py::test_resume_after_kill",
    "tests/test_gallery.py::",
    "tests/test_planning.py::test_a_million",
)


def pytest_collection_modifyitems(config, items):
    """Under pytest-xdist (--dist loadgroup): the costly tests first (COSTLY), and the
    tests that share a costly fixture on one worker, so it is made once: the Ray
    cluster and the documentation site (session-wide), and each module's
    module-scoped fixtures (the browser, a model built once per module)."""
    items.sort(key=lambda item: not item.nodeid.startswith(COSTLY))  # stable: order kept
    for item in items:
        fixtures = set(getattr(item, "fixturenames", ()))
        if "ray_cluster" in fixtures:
            item.add_marker(pytest.mark.xdist_group("ray"))
            continue
        if "docs_site" in fixtures:  # the built site (tests/docs/conftest.py)
            item.add_marker(pytest.mark.xdist_group("docs"))
            continue
        module = getattr(item, "module", None)
        defs = getattr(getattr(item, "_fixtureinfo", None), "name2fixturedefs", {})
        shared = any(d[-1].scope == "module" for d in defs.values() if d)
        if module is not None and shared:
            item.add_marker(pytest.mark.xdist_group(module.__name__))


@pytest.fixture(scope="session")
def taxi():
    return qlearn.from_gymnasium("taxi")


@pytest.fixture(scope="session")
def ray_cluster():
    """A real local Ray cluster, started once per test session (the sweep's tests and
    the documentation's Ray blocks share it: they run on one worker, xdist_group "ray")."""
    os.environ.setdefault("RAY_USAGE_STATS_ENABLED", "0")
    import ray

    ray.init(
        num_cpus=2,
        include_dashboard=False,
        object_store_memory=200 * 1024 * 1024,
        configure_logging=False,
        log_to_driver=False,
    )
    yield ray
    ray.shutdown()
