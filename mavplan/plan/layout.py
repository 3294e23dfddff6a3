"""The one place for HiGHS index arithmetic: which column is x at step k, in the MILP and in the node LPs.

``Layout`` is the MILP's decision vector, N = ``planner.n_steps``:

- ``pos[k, i]``, ``vel[k, i]`` for k = 0..N, axis i = x, y, z (continuous, ENU metres, m/s);
- ``acc_pos[k, i]``, ``acc_neg[k, i]`` for k = 0..N-1: the acceleration held over step k is
  ``acc_pos - acc_neg``, both in [0, a_max_i]; the objective (eq. 15 read as the L1 norm it means) is
  ``Σ_k Σ_i (acc_pos + acc_neg)`` = Σ |a| (at an optimum at most one of the pair is non-zero);
- ``beta[K]`` (binary) for each candidate arrival step K: β_K = 1 puts step K on the goal (eq. 6), Σβ = 1;
- ``side[k, b, s]`` (binary) for each step k, obstacle b and face s that the model keeps: 1 when step k lies
  beyond face s of the inflated box b.  Faces s = 0..5 are x ≥ max, x ≤ min, y ≥ max, y ≤ min, z ≥ max,
  z ≤ min (the order of eq. 11, ``FACES``); s = 6..11: steps k and k+1 both beyond face s − 6 (between steps);
- ``sector[k, j]`` (binary, envelope with a minimum speed only): the horizontal velocity of step k in sector j.

``AxesLayout`` is the node LP of ``mavplan.plan.relax`` over some axes: per axis a block of p_0..p_N,
v_0..v_N, a+_0..a+_{N-1}, a−_0..a−_{N-1}.  Both answer ``pos``, ``vel``, ``acc_pos``, ``acc_neg`` by step and
axis, so the rows of ``mavplan.plan.model`` are written once for both.  ``Rows`` collects rows as triplets.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

FACES = ((0, +1), (0, -1), (1, +1), (1, -1), (2, +1), (2, -1))  # (axis, +1: beyond max, -1: below min)


@dataclass
class Layout:
    """Column layout of the decision vector; every "which column is x at step k" lives here."""

    n_steps: int
    n_boxes: int
    beta_steps: tuple[int, ...] = ()
    side_keys: list[tuple[int, int, int]] = field(default_factory=list)  # (k, box, face) per binary; face 6+s: segment k→k+1
    sector_keys: list[tuple[int, int]] = field(default_factory=list)  # (k, sector) per minimum-speed binary

    def __post_init__(self) -> None:
        n = self.n_steps
        self._pos0 = 0
        self._vel0 = 3 * (n + 1)
        self._ap0 = 6 * (n + 1)
        self._am0 = self._ap0 + 3 * n
        self._beta0 = self._am0 + 3 * n
        self._beta_index = {k: self._beta0 + j for j, k in enumerate(self.beta_steps)}
        self._side0 = self._beta0 + len(self.beta_steps)
        self._side_index: dict[tuple[int, int, int], int] = {}

    @property
    def n_continuous(self) -> int:
        return self._beta0

    @property
    def n_cols(self) -> int:
        return self._side0 + len(self.side_keys) + len(self.sector_keys)

    def pos(self, k: int, i: int) -> int:
        return self._pos0 + 3 * k + i

    def vel(self, k: int, i: int) -> int:
        return self._vel0 + 3 * k + i

    def acc_pos(self, k: int, i: int) -> int:
        return self._ap0 + 3 * k + i

    def acc_neg(self, k: int, i: int) -> int:
        return self._am0 + 3 * k + i

    def beta(self, k: int) -> int:
        return self._beta_index[k]

    def add_side(self, k: int, b: int, s: int) -> int:
        assert not self.sector_keys, "side binaries come before the sector binaries"
        col = self._side0 + len(self.side_keys)
        self.side_keys.append((k, b, s))
        self._side_index[(k, b, s)] = col
        return col

    def add_seg(self, k: int, b: int, s: int) -> int:
        """A binary "steps k and k+1 both beyond face s of box b" (inter-sample avoidance)."""
        return self.add_side(k, b, 6 + s)

    def side(self, k: int, b: int, s: int) -> int | None:
        return self._side_index.get((k, b, s))

    def add_sector(self, k: int, j: int) -> int:
        """A binary "the horizontal velocity of step k lies in heading sector j" (the minimum speed)."""
        col = self.n_cols
        self.sector_keys.append((k, j))
        return col

    def unpack(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(pos (N+1, 3), vel (N+1, 3), acc (N, 3)) from a solution vector x (n_cols,)."""
        n = self.n_steps
        pos = x[self._pos0:self._pos0 + 3 * (n + 1)].reshape(n + 1, 3)
        vel = x[self._vel0:self._vel0 + 3 * (n + 1)].reshape(n + 1, 3)
        acc = (x[self._ap0:self._ap0 + 3 * n] - x[self._am0:self._am0 + 3 * n]).reshape(n, 3)
        return pos.copy(), vel.copy(), acc

    def pack(self, pos: np.ndarray, vel: np.ndarray, acc: np.ndarray, arrival_step: int,
             sides: dict[tuple[int, int, int], float] | None = None) -> np.ndarray:
        """A full solution vector (n_cols,) from a trajectory (for warm starts); sides default to "beyond"."""
        x = np.zeros(self.n_cols)
        n = self.n_steps
        x[self._pos0:self._pos0 + 3 * (n + 1)] = np.asarray(pos).ravel()
        x[self._vel0:self._vel0 + 3 * (n + 1)] = np.asarray(vel).ravel()
        a = np.asarray(acc).ravel()
        x[self._ap0:self._ap0 + 3 * n] = np.maximum(a, 0.0)
        x[self._am0:self._am0 + 3 * n] = np.maximum(-a, 0.0)
        for k, col in self._beta_index.items():
            x[col] = 1.0 if k == arrival_step else 0.0
        for key, col in self._side_index.items():
            x[col] = (sides or {}).get(key, 0.0)
        return x


class AxesLayout:
    """Columns of a node LP over ``axes`` (axis numbers 0..2, in order): one block of 4N+2 columns per axis."""

    def __init__(self, n_steps: int, axes: tuple[int, ...]) -> None:
        self.n_steps = n_steps
        self.axes = tuple(axes)
        self.block = 4 * n_steps + 2
        self._start = {i: b * self.block for b, i in enumerate(self.axes)}
        self.n_cols = self.block * len(self.axes)

    def pos(self, k: int, i: int) -> int:
        return self._start[i] + k

    def vel(self, k: int, i: int) -> int:
        return self._start[i] + self.n_steps + 1 + k

    def acc_pos(self, k: int, i: int) -> int:
        return self._start[i] + 2 * self.n_steps + 2 + k

    def acc_neg(self, k: int, i: int) -> int:
        return self._start[i] + 3 * self.n_steps + 2 + k

    def pos_cols(self, i: int) -> np.ndarray:
        """Columns p_0..p_N of axis i (N+1,)."""
        return np.arange(self.pos(0, i), self.pos(0, i) + self.n_steps + 1, dtype=np.int32)

    def unpack(self, x: np.ndarray, i: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(pos (N+1,), vel (N+1,), acc (N,)) of axis i from a solution x (n_cols,)."""
        n, s = self.n_steps, self._start[i]
        return (x[s:s + n + 1], x[s + n + 1:s + 2 * n + 2],
                x[s + 2 * n + 2:s + 3 * n + 2] - x[s + 3 * n + 2:s + 4 * n + 2])


class Rows:
    """Rows lo ≤ Σ v·x[c] ≤ hi collected as triplets (row, column, value)."""

    def __init__(self) -> None:
        self.r: list[int] = []
        self.c: list[int] = []
        self.v: list[float] = []
        self.lo: list[float] = []
        self.hi: list[float] = []

    def __len__(self) -> int:
        return len(self.lo)

    def add(self, cols: list[int], vals: list[float], lo: float, hi: float) -> None:
        row = len(self.lo)
        self.r.extend([row] * len(cols))
        self.c.extend(cols)
        self.v.extend(vals)
        self.lo.append(lo)
        self.hi.append(hi)

    def csr_parts(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(starts (rows,), index, value) in the row-wise form of ``highspy.Highs.addRows``."""
        r = np.asarray(self.r, np.int64)
        order = np.argsort(r, kind="stable")
        starts = np.searchsorted(r[order], np.arange(len(self.lo)))
        return starts.astype(np.int32), np.asarray(self.c, np.int32)[order], np.asarray(self.v, float)[order]
