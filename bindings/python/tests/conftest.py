"""Shared fixtures: the CLI and source/build folders come from ctest's environment."""

import os
import shutil

import pytest


@pytest.fixture(scope="session")
def cli():
    path = os.environ.get("AF_CLI") or shutil.which("angioforce")
    if not path or not os.path.exists(path):
        pytest.fail("AF_CLI (the angioforce executable) is not set; run through ctest")
    return path


@pytest.fixture(scope="session")
def source_dir():
    return os.environ.get("AF_SOURCE_DIR",
                          os.path.abspath(os.path.join(os.path.dirname(__file__), "../../..")))
