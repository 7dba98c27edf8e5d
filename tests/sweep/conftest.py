import pytest


@pytest.fixture(scope="session")
def ray_cluster():
    """A real local Ray cluster, started once per test session."""
    import os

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
