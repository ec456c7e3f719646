"""Shared by the Python tests and the trainer's end-to-end tests: the train executable."""

import pathlib

import pytest


def pytest_addoption(parser):
    parser.addoption("--train", default=None, help="path of the train executable")


@pytest.fixture(scope="session")
def train_exe(request):
    path = request.config.getoption("--train")
    if path is None:
        path = pathlib.Path(__file__).resolve().parents[1] / "build" / "train"
    path = pathlib.Path(path)
    if not path.is_file():
        pytest.skip(f"train executable not built at {path} (PENDULUM_BUILD_TRAINER=ON)")
    return path
