"""Fixtures shared by the integration tests."""

from __future__ import annotations

import pytest


@pytest.fixture
def one_torch_thread():
    """The networks here are tiny: one torch thread beats two on a shared two-core machine, by far."""
    import torch

    before = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(before)
