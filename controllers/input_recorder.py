"""Every control tick's inputs, kept in contiguous arrays (the benchmark replays them)."""

from __future__ import annotations

import numpy as np


class InputRecorder:
    """Every tick's (state, references, time) in a few large arrays (the benchmark replays them).

    Rows go into preallocated blocks that double when full: thousands of small copies would scatter
    the heap, and a walk run after such a recording was measured about 9 % slower.
    """

    def __init__(self, n_x: int, n_r: int, capacity: int = 4096):
        self._x, self._r, self._t = np.empty((capacity, n_x)), np.empty((capacity, n_r)), np.empty(capacity)
        self._n = 0

    def append(self, x: np.ndarray, r: np.ndarray, t_s: float) -> None:
        """Record one tick."""
        if self._n == len(self._t):
            self._x, self._r, self._t = (np.concatenate([a, np.empty_like(a)]) for a in (self._x, self._r, self._t))
        self._x[self._n], self._r[self._n], self._t[self._n] = x, r, t_s
        self._n += 1

    def __len__(self) -> int:
        return self._n

    def __iter__(self):
        """(state, references, time) of each recorded tick, in order (row views)."""
        return zip(self._x[: self._n], self._r[: self._n], self._t[: self._n].tolist())
