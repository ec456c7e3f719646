import pathlib

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]
DATA = ROOT.parent / "shared" / "data"


@pytest.fixture(scope="session")
def shared_data():
    """The reference recordings beside the project; tests needing them skip without them."""
    if not DATA.is_dir():
        pytest.skip(f"reference data not found at {DATA}")
    return DATA
