"""One body's pose samples as typed columns, in integer nanoseconds.

The read/decode stage (:mod:`ermtrace.ingest.decode`) fills them, the tf stage
(:mod:`ermtrace.ingest.tf`) composes them into world poses, and the clean stage
(:mod:`ermtrace.ingest.clean`) turns them into the canonical pose table.
"""

from __future__ import annotations

from array import array

import numpy as np

from ermtrace.ingest import messages as m

NS = 1_000_000_000
"""Nanoseconds a second: every time in ingest is an integer count of them."""


class Samples:
    """One body's pose samples as typed columns (8 bytes a value, not a Python tuple),
    so what ingest holds is close to the size of the canonical trace itself.

    ``log`` and ``order`` (the reader's rank of the message) put samples read batch by
    batch back into log-time order with :meth:`sort`."""

    __slots__ = ("log", "norm", "order", "t", "x", "y", "yaw")

    def __init__(self) -> None:
        self.t, self.log, self.order = array("q"), array("q"), array("q")
        self.x, self.y, self.yaw, self.norm = array("d"), array("d"), array("d"), array("d")

    def add(self, s: m.PoseSample, log_ns: int, order: int = 0) -> None:
        self.t.append(s.t)
        self.log.append(log_ns)
        self.order.append(order)
        self.x.append(s.x)
        self.y.append(s.y)
        self.yaw.append(s.yaw)
        self.norm.append(s.quat_norm)

    def add_arrays(
        self,
        t: np.ndarray,
        log: np.ndarray,
        order: np.ndarray,
        x: np.ndarray,
        y: np.ndarray,
        yaw: np.ndarray,
        norm: np.ndarray,
    ) -> None:
        """Many samples at once (bulk-decoded)."""
        for name, a in (
            ("t", t),
            ("log", log),
            ("order", order),
            ("x", x),
            ("y", y),
            ("yaw", yaw),
            ("norm", norm),
        ):
            col = getattr(self, name)
            col.frombytes(
                np.ascontiguousarray(
                    a, dtype=np.int64 if col.typecode == "q" else np.float64
                ).tobytes()
            )

    def extend(self, other: Samples) -> None:
        for name in self.__slots__:
            getattr(self, name).extend(getattr(other, name))

    def sort(self) -> None:
        """Stable sort by (recording time, read order): the order a time-ordered merge of
        the log's messages would have delivered them in."""
        log, order = self.column("log"), self.column("order")
        if (
            len(log) < 2
            or ((np.diff(log) > 0) | ((np.diff(log) == 0) & (np.diff(order) >= 0))).all()
        ):
            return
        idx = np.argsort(order, kind="stable")
        idx = idx[np.argsort(log[idx], kind="stable")]
        for name in self.__slots__:
            col = getattr(self, name)
            setattr(self, name, array(col.typecode, self.column(name)[idx].tobytes()))

    def __len__(self) -> int:
        return len(self.t)

    def column(self, name: str) -> np.ndarray:
        a = getattr(self, name)
        dtype = np.int64 if a.typecode == "q" else np.float64
        return np.frombuffer(a, dtype=dtype).copy() if len(a) else np.empty(0, dtype)
