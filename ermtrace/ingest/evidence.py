"""Which body is the robot, by evidence: candidates scored and ranked for ``inspect``.

Every pose topic and tf child frame is a candidate. Each earns points for what the
log shows about it (``docs/ingest.md``, "Discovery"):

- its motion follows the commands (above all): the body's turn rate and forward speed
  over each action step (String labels) or each window of velocity commands (Twist),
  from its poses (``x``, ``y`` and the unwrapped yaw differenced over the step, in the
  body frame), correlated with the commanded turn (``left`` +1, ``straight`` 0,
  ``right`` -1, or per-label means differing for labels it cannot read) or with
  ``angular.z`` / ``linear.x``: ``W_FOLLOW * r`` when ``r >= FOLLOW_R`` and the
  correlation is significant (Fisher ``z >= FOLLOW_Z`` over the independent changes);
- its name: a REP-105 base frame (``base_link`` / ``base_footprint`` under ``odom`` or
  ``map``), else a name that says robot (``robot``, ``turtlebot``, ``husky``, ...);
- being the log's only ``nav_msgs/Odometry``.

A static body (no motion, or a chain of ``/tf_static`` edges) is never chosen, nor is
a frame fixed by a static edge to another candidate (a sensor on the robot). The work
is bounded: topics with fewer than ``MIN_MESSAGES`` messages are not read, at most
``MAX_READ`` topics are read (once, together), each body is subsampled to
``MAX_SAMPLES`` poses and each command stream to ``MAX_WINDOWS`` windows.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ermtrace.ingest import tf

NS = 1_000_000_000
W_FOLLOW = 6.0
W_REP105 = 2.0
W_NAME = 1.5
W_ODOMETRY = 1.5
FOLLOW_R = 0.5
FOLLOW_Z = 2.33  # one-sided p < 0.01
CHOOSE_SCORE = 1.5
TIE_MARGIN = 0.5
MIN_SEGMENTS = 5
MIN_MESSAGES = 10
MAX_READ = 64
MAX_SAMPLES = 20_000
MAX_WINDOWS = 2_000
MAX_LABELS_TIMED = 100_000
STATIC_M = 0.01
STATIC_RAD = 0.02
COVER_NS = NS // 2
ROBOT_WORDS = (
    "robot",
    "turtlebot",
    "amcl",
    "jackal",
    "husky",
    "pioneer",
    "kobuki",
    "create3",
    "tiago",
    "fetch",
    "vehicle",
    "ego",
    "self",
    "base_link",
    "base_footprint",
)
REP105_BASES = ("base_link", "base_footprint")
REP105_PARENTS = ("odom", "map")


@dataclass
class Motion:
    """One body's poses by recording time: ``t`` (ns, sorted), ``x``, ``y`` (m) and the
    unwrapped yaw (rad), at most ``MAX_SAMPLES`` of them."""

    t: np.ndarray
    x: np.ndarray
    y: np.ndarray
    yaw: np.ndarray

    @classmethod
    def of(cls, t: np.ndarray, x: np.ndarray, y: np.ndarray, yaw: np.ndarray) -> Motion:
        t = np.asarray(t, dtype=np.int64)
        ok = np.isfinite(x) & np.isfinite(y) & np.isfinite(yaw)
        order = np.argsort(t[ok], kind="stable")
        t, x, y, yaw = (np.asarray(a)[ok][order] for a in (t, x, y, yaw))
        yaw = np.unwrap(yaw)  # before subsampling, while samples are close
        if len(t) > MAX_SAMPLES:
            pick = np.linspace(0, len(t) - 1, MAX_SAMPLES).round().astype(np.int64)
            t, x, y, yaw = t[pick], x[pick], y[pick], yaw[pick]
        return cls(t, x, y, yaw)

    @property
    def static(self) -> bool:
        """No motion worth the name: position within ``STATIC_M``, yaw within ``STATIC_RAD``."""
        if len(self.t) < 2:
            return True
        return bool(
            np.ptp(self.x) < STATIC_M
            and np.ptp(self.y) < STATIC_M
            and np.ptp(self.yaw) < STATIC_RAD
        )

    def rates(self, a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Mean turn rate (rad/s) and forward speed (m/s, along the mean heading) over each
        interval ``[a, b)`` (ns), and which intervals the samples cover at both ends."""
        t = self.t
        if len(t) < 2:
            z = np.zeros(len(a))
            return z, z, np.zeros(len(a), dtype=bool)
        ok = (b > a) & _covered(t, a) & _covered(t, b)
        tf_ = t.astype(float)
        xa, xb = np.interp(a, tf_, self.x), np.interp(b, tf_, self.x)
        ya, yb = np.interp(a, tf_, self.y), np.interp(b, tf_, self.y)
        wa, wb = np.interp(a, tf_, self.yaw), np.interp(b, tf_, self.yaw)
        dt = np.where(ok, (b - a) / NS, 1.0)
        head = (wa + wb) / 2
        turn = (wb - wa) / dt
        speed = ((xb - xa) * np.cos(head) + (yb - ya) * np.sin(head)) / dt
        return turn, speed, ok


def _covered(t: np.ndarray, at: np.ndarray) -> np.ndarray:
    """Is a sample within ``COVER_NS`` of each time, inside the samples' span?"""
    i = np.clip(np.searchsorted(t, at), 1, len(t) - 1)
    near = np.minimum(np.abs(t[i] - at), np.abs(at - t[i - 1]))
    return (at >= t[0]) & (at <= t[-1]) & (near <= COVER_NS)


@dataclass
class Follow:
    """How one body's motion follows one command stream: the signal compared, the
    correlation ``r`` over ``n`` independent changes, its Fisher ``z``."""

    commands: str
    signal: str
    r: float
    n: int

    @property
    def z(self) -> float:
        if self.n <= 3:
            return 0.0
        return math.atanh(min(max(self.r, -0.999999), 0.999999)) * math.sqrt(self.n - 3)

    @property
    def significant(self) -> bool:
        return self.r >= FOLLOW_R and self.z >= FOLLOW_Z and self.n >= MIN_SEGMENTS

    def text(self) -> str:
        return f"{self.signal} follows {self.commands}: r={self.r:.2f} over {self.n} changes"

    def to_dict(self) -> dict[str, Any]:
        return {
            "commands": self.commands,
            "signal": self.signal,
            "r": round(self.r, 4),
            "n": self.n,
            "z": round(self.z, 3),
            "significant": self.significant,
        }


def _pearson(a: np.ndarray, b: np.ndarray) -> float | None:
    if len(a) < 3 or np.std(a) < 1e-9 or np.std(b) < 1e-12:
        return None
    return float(np.corrcoef(a, b)[0, 1])


def _changes(cmd: np.ndarray) -> int:
    """Independent pieces of a command series: 1 + the number of steps that change it by
    more than a tenth of its spread (a held command is one piece, however long)."""
    if len(cmd) < 2:
        return len(cmd)
    return 1 + int((np.abs(np.diff(cmd)) > 0.1 * float(np.std(cmd))).sum())


def follows_labels(
    motion: Motion,
    topic: str,
    starts: list[tuple[int, str]],
    translate: Callable[[str], str | None],
) -> Follow | None:
    """The body's turn rate over each step against the step's label: the turn each label
    commands (left +1, straight 0, right -1) when every label reads as one, else how far
    the labels' mean turn rates differ (the correlation ratio)."""
    if len(starts) < MIN_SEGMENTS + 1:
        return None
    t = np.array([s for s, _ in starts], dtype=np.int64)
    labels = [lab for _, lab in starts]
    if len(t) - 1 > MAX_WINDOWS:
        pick = np.linspace(0, len(t) - 2, MAX_WINDOWS).round().astype(np.int64)
    else:
        pick = np.arange(len(t) - 1)
    turn, _, ok = motion.rates(t[pick], t[pick + 1])
    turn, pick = turn[ok], pick[ok]
    if len(pick) < MIN_SEGMENTS:
        return None
    names = [labels[i] for i in pick.tolist()]
    actions = [translate(lab) for lab in names]
    if all(a is not None for a in actions):
        code = np.array([{"left": 1.0, "straight": 0.0, "right": -1.0}[a or ""] for a in actions])
        r = _pearson(code, turn)
        n = _changes(code)
        return None if r is None else Follow(topic, "turn rate", r, n)
    groups = np.unique(np.array(names), return_inverse=True)[1]
    if groups.max() == 0 or np.std(turn) < 1e-12:
        return None
    means = np.bincount(groups, turn) / np.bincount(groups)
    eta = math.sqrt(
        float(((means[groups] - turn.mean()) ** 2).sum() / ((turn - turn.mean()) ** 2).sum())
    )
    return Follow(topic, "turn rate by label", eta, _changes(groups.astype(float)))


def follows_twists(
    motion: Motion, topic: str, twists: list[tuple[int, float, float]]
) -> Follow | None:
    """The body's turn rate and forward speed over windows of the command stream against
    the mean commanded ``angular.z`` and ``linear.x`` (the better of the two)."""
    if len(twists) < MIN_SEGMENTS:
        return None
    arr = np.array(twists, dtype=float)
    t = np.array([tw[0] for tw in twists], dtype=np.int64)
    order = np.argsort(t, kind="stable")
    t, lin, ang = t[order], arr[order, 1], arr[order, 2]
    fin = np.isfinite(lin) & np.isfinite(ang)
    t, lin, ang = t[fin], lin[fin], ang[fin]
    if len(t) < MIN_SEGMENTS:
        return None
    span = int(t[-1] - t[0])
    period = float(np.median(np.diff(t))) if len(t) > 1 else 0.0
    width = max(NS // 2, int(5 * period), span // MAX_WINDOWS + 1)
    k = (t - t[0]) // width
    count = np.bincount(k)
    used = np.flatnonzero(count)
    cw = (np.bincount(k, ang) / np.maximum(count, 1))[used]
    cv = (np.bincount(k, lin) / np.maximum(count, 1))[used]
    a = t[0] + used * width
    turn, speed, ok = motion.rates(a, a + width)
    best: Follow | None = None
    for signal, cmd, body in (("turn rate", cw, turn), ("speed", cv, speed)):
        r = _pearson(cmd[ok], body[ok])
        if r is None:
            continue
        f = Follow(topic, signal, r, _changes(cmd[ok]))
        if best is None or (f.significant, f.r) > (best.significant, best.r):
            best = f
    return best


@dataclass
class Candidate:
    """One body that could be the robot, with its evidence as ``(points, why)``."""

    name: str
    kind: str  # "topic" or "frame"
    static: bool = False
    moving: bool | None = None  # None: its poses were not read
    attached_to: str | None = None
    tested: bool = False  # there were commands to compare its motion with
    follows: Follow | None = None
    evidence: list[tuple[float, str]] = field(default_factory=list)

    @property
    def label(self) -> str:
        return self.name if self.kind == "topic" else f"tf frame {self.name}"

    @property
    def score(self) -> float:
        return 0.0 if self.static else round(sum(p for p, _ in self.evidence), 3)

    @property
    def eligible(self) -> bool:
        return not self.static and self.attached_to is None and self.score >= CHOOSE_SCORE

    def notes(self) -> list[str]:
        out = [f"{why} (+{p:g})" for p, why in self.evidence if p]
        if self.static:
            out.append("static: never the robot")
        elif self.attached_to is not None:
            out.append(f"fixed to {self.attached_to} by a static transform (a part of it)")
        elif self.follows is not None and not self.follows.significant:
            out.append(f"moves, not with the commands ({self.follows.text()})")
        elif self.moving is None:
            out.append("motion not read")
        elif self.follows is None and self.moving:
            out.append(
                "moves; its motion and the commands do not both vary enough to compare"
                if self.tested
                else "moves; no commands to compare with"
            )
        return out

    def to_dict(self) -> dict[str, Any]:
        return {
            "candidate": self.label,
            "kind": self.kind,
            "score": self.score,
            "static": self.static,
            "moving": self.moving,
            "attached_to": self.attached_to,
            "follows": None if self.follows is None else self.follows.to_dict(),
            "evidence": self.notes(),
        }


def name_evidence(c: Candidate, ancestors: list[str]) -> None:
    """Points for the name: REP-105's base frame under odom or map, else a robot's name."""
    low = c.name.lower().strip("/")
    leaf = low.rsplit("/", 1)[-1]
    up = [a.lower().rsplit("/", 1)[-1] for a in ancestors]
    if c.kind == "frame" and leaf in REP105_BASES and any(p in REP105_PARENTS for p in up):
        parent = next(p for p in reversed(up) if p in REP105_PARENTS)
        c.evidence.append((W_REP105, f"REP-105 base frame {leaf} under {parent}"))
        return
    words = [w for w in ROBOT_WORDS if w in low]
    if words:
        c.evidence.append((W_NAME, f"its name says robot ({words[0]!r})"))


def motion_evidence(
    c: Candidate, motion: Motion | None, tests: list[Callable[[Motion], Follow | None]]
) -> None:
    """Static or moving, and how well the motion follows each command stream (the best)."""
    if motion is None:
        return
    c.moving = not motion.static
    c.tested = bool(tests)
    if not c.moving:
        c.static = True
        return
    for test in tests:
        f = test(motion)
        if f is not None and (
            c.follows is None or (f.significant, f.r) > (c.follows.significant, c.follows.r)
        ):
            c.follows = f
    if c.follows is not None and c.follows.significant:
        c.evidence.insert(0, (round(W_FOLLOW * c.follows.r, 3), c.follows.text()))


@dataclass
class Ranking:
    """The candidates best first, the chosen one (if any) and how sure the choice is:
    ``high`` (its motion follows the commands), ``medium`` (name or type only, no
    commands to test its motion against), ``low`` (name or type, but its motion does
    not follow the commands there are)."""

    ranked: list[Candidate]
    chosen: Candidate | None
    confidence: str | None
    why: str


def rank(cands: list[Candidate], commands: list[str]) -> Ranking:
    """Rank by score (ties: topics before frames, then by name) and choose."""
    ranked = sorted(cands, key=lambda c: (-c.score, c.static, c.kind != "topic", c.name))
    eligible = [c for c in ranked if c.eligible]
    if not ranked:
        return Ranking(ranked, None, None, "the log has no pose topic and no tf frame")
    if not eligible:
        moving = [c for c in ranked if not c.static]
        why = (
            "every candidate is static"
            if not moving
            else f"no candidate's motion follows the commands ({', '.join(commands) or 'none found'}) "
            "and no name or type says robot: set robot_topic or robot_frame"
        )
        return Ranking(ranked, None, None, why)
    best = eligible[0]
    if best.follows is not None and best.follows.significant:
        also = [c.label for c in eligible[1:] if c.follows is not None and c.follows.significant]
        why = f"its motion follows the commands: {best.follows.text()}"
        if also:
            why += f"; also following (the robot seen twice?): {', '.join(also[:3])}"
        return Ranking(ranked, best, "high", why + " (evidence: check it)")
    if len(eligible) > 1 and eligible[1].score > best.score - TIE_MARGIN:
        tied = ", ".join(c.label for c in eligible if c.score > best.score - TIE_MARGIN)
        return Ranking(
            ranked, None, None, f"candidates tie ({tied}): set robot_topic or robot_frame"
        )
    because = "; ".join(why for p, why in best.evidence if p)
    if best.follows is not None:
        return Ranking(
            ranked,
            best,
            "low",
            f"{because} (guess, low confidence: its motion does not follow the commands, "
            f"{best.follows.text()}; check it)",
        )
    if commands and best.moving:
        note = "its motion could not be compared with the commands"
    elif best.moving is None:
        note = "its motion was not read"
    else:
        note = "no commands to compare its motion with"
    return Ranking(ranked, best, "medium", f"{because} (guess: check it; {note})")


def frame_motion(tree: tf.Tree, parents: dict[str, tf.Edge], frame: str) -> Motion | None:
    """A tf frame's poses in the root of its tree, by recording time (the stamps of a
    driver that never sets them would make every frame look static)."""
    path = tree.path(frame, parents)
    if not path:
        return None
    timed = [_log_timed(e) for e in path]
    body = tf.compose(timed, NS)
    return Motion.of(body.t, body.x, body.y, body.yaw)


def _log_timed(e: tf.Edge) -> tf.Edge:
    return tf.Edge(e.parent, e.child, e.static, e.log, e.log, e.x, e.y, e.yaw, e.norm)
