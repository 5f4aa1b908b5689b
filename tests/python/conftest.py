import os
import pathlib

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]


@pytest.fixture
def data_dir():
    return ROOT / "data"


@pytest.fixture
def kessler_bin():
    return os.environ.get("KESSLER_BIN", str(ROOT / "build" / "kessler"))
