import os
import sys

import pytest

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

from uvms_model.model import UVMSModel  # noqa: E402
from uvms_model.model_params import load_model_params  # noqa: E402


@pytest.fixture(scope="session")
def params():
    return load_model_params()


@pytest.fixture(scope="session")
def model(params):
    return UVMSModel(params)
