"""The agent tests run torch on one thread: on a busy 2-core machine more threads spin."""

from __future__ import annotations

import pytest
import torch


@pytest.fixture(autouse=True, scope="session")
def one_torch_thread():
    torch.set_num_threads(1)
