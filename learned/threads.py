"""Torch's intra-op thread count, set for a block."""

import contextlib

import torch


@contextlib.contextmanager
def torch_threads(n: int):
    """Runs the block with ``n`` torch threads, then restores the previous count."""
    previous = torch.get_num_threads()
    torch.set_num_threads(n)
    try:
        yield
    finally:
        torch.set_num_threads(previous)
