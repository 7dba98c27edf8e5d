import sys
from pathlib import Path

import pytest

import qlearn

sys.path.insert(0, str(Path(__file__).parent))


@pytest.fixture(scope="session")
def taxi():
    return qlearn.from_gymnasium("taxi")
