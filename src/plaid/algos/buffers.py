"""Storage shared by the learners: a ring buffer of named rows, and savable random generators."""

from __future__ import annotations

from typing import Any

import numpy as np
import torch


class RingBuffer:
    """The newest ``capacity`` rows of named fields, in preallocated numpy arrays.

    ``fields`` maps each name to ``(row shape, dtype)``; each field is an attribute (an array of
    ``(capacity,) + shape``). Observations wider than their field (a blind learner given 104-d
    observations) keep their first columns.
    """

    def __init__(self, capacity: int, fields: dict[str, tuple[tuple[int, ...], Any]],
                 name: str = "buffer"):
        self.capacity = int(capacity)
        self.fields = dict(fields)
        self.name = name
        for field, (shape, dtype) in self.fields.items():
            setattr(self, field, np.zeros((self.capacity,) + tuple(shape), dtype=dtype))
        self.ptr = 0  # the next row to write
        self.size = 0

    def __len__(self) -> int:
        return self.size

    def add(self, **rows: np.ndarray) -> None:
        if set(rows) != set(self.fields):
            raise ValueError(f"{self.name}.add takes {sorted(self.fields)}, got {sorted(rows)}")
        n = len(next(iter(rows.values())))
        keep = slice(max(0, n - self.capacity), n)  # only the newest fit
        if n > self.capacity:
            self.ptr = (self.ptr + n - self.capacity) % self.capacity
            n = self.capacity
        idx = (self.ptr + np.arange(n)) % self.capacity
        for field, (shape, _) in self.fields.items():
            value = np.asarray(rows[field])[keep]
            if shape:
                value = value[..., :shape[-1]]
            getattr(self, field)[idx] = value
        self.ptr = (self.ptr + n) % self.capacity
        self.size = min(self.size + n, self.capacity)

    def newest(self, n: int) -> np.ndarray:
        """Row indices of the ``n`` newest rows (at most the buffer's size)."""
        n = min(n, self.size)
        return (self.ptr - n + np.arange(n)) % self.capacity

    def clear(self) -> None:
        self.ptr = self.size = 0

    def batch(self, idx: np.ndarray) -> dict[str, torch.Tensor]:
        return {field: torch.from_numpy(getattr(self, field)[idx]) for field in self.fields}

    def state_dict(self) -> dict[str, Any]:
        """The stored rows in storage order (tensors), with the write position."""
        out: dict[str, Any] = {field: torch.from_numpy(getattr(self, field)[:self.size].copy())
                               for field in self.fields}
        out.update(ptr=self.ptr, size=self.size, capacity=self.capacity)
        return out

    def load_state_dict(self, state: dict[str, Any]) -> None:
        size, capacity = int(state["size"]), int(state["capacity"])
        if capacity != self.capacity:
            raise ValueError(f"{self.name} capacity {capacity} in the state, {self.capacity} here")
        for field, (shape, _) in self.fields.items():
            got = tuple(state[field].shape[1:])
            if got != tuple(shape):
                raise ValueError(f"{self.name} rows of {field} have shape {got} in the state, "
                                 f"{tuple(shape)} here")
        for field in self.fields:
            array = getattr(self, field)
            array[:size] = state[field].numpy()
            array[size:] = 0
        self.ptr, self.size = int(state["ptr"]), size


def new_rng(seed: int | None = None) -> np.random.Generator:
    """A PCG64 generator seeded with ``seed``, or with a number drawn from torch's global RNG
    (so that ``torch.manual_seed`` makes it reproducible)."""
    if seed is None:
        seed = int(torch.randint(0, 2**62, (1,), dtype=torch.int64).item())
    return np.random.Generator(np.random.PCG64(seed))


def rng_state(rng: np.random.Generator) -> dict:
    """A generator's state as plain Python data (loadable with ``weights_only=True``)."""

    def plain(value: Any) -> Any:
        if isinstance(value, dict):
            return {k: plain(v) for k, v in value.items()}
        return int(value) if isinstance(value, np.integer) else value

    return plain(rng.bit_generator.state)


def rng_from_state(state: dict) -> np.random.Generator:
    """The PCG64 generator that :func:`rng_state` described."""
    rng = np.random.Generator(np.random.PCG64())
    rng.bit_generator.state = state
    return rng
