"""Figures against their baseline images in tests/images/ (matplotlib's image
comparison). QLEARN_REGEN_IMAGES=1 writes the baselines instead of comparing; look at
what changed before committing them."""

import os
import shutil
from pathlib import Path

from matplotlib.testing.compare import compare_images

IMAGES = Path(__file__).parent / "images"
TOLERANCE = 2.0  # RMS difference of pixel values (0-255): fonts and antialiasing, not content


def assert_looks_like(actual: Path, name: str) -> None:
    expected = IMAGES / name
    if os.environ.get("QLEARN_REGEN_IMAGES") == "1" or not expected.exists():
        if os.environ.get("CI") == "true" and not expected.exists():
            raise AssertionError(f"no baseline image {expected}")
        shutil.copyfile(actual, expected)
        return
    failure = compare_images(str(expected), str(actual), tol=TOLERANCE)
    assert failure is None, failure
