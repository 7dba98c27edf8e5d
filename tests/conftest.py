import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).parent))


@pytest.fixture(scope="session")
def taxi():
    from qlearn import FiniteMDP

    return FiniteMDP.from_gymnasium("taxi")
