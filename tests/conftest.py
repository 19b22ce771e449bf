import pytest

from evoimrl.config import load_config


@pytest.fixture(scope="session")
def smoke():
    return load_config("smoke")


@pytest.fixture(scope="session")
def literal():
    return load_config("literal")
