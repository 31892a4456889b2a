"""Fixtures shared by the test suite."""

import pytest
import torch


@pytest.fixture(scope="module")
def one_torch_thread():
    """PyTorch on one thread for a module: multi-threaded kernels (orthogonal init, small
    minibatches) crawl when the machine's two cores are shared with the simulation."""
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(threads)
