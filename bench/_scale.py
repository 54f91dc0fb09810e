"""A log of many objects for the scale bench and tests: ``k`` objects x ``actions``.

simgen's 2 m arena holds a dozen objects; ERM's pair search is tested at a few hundred,
so this builds the observations table directly with simple kinematics: a robot that
turns 30 degrees or drives 5 cm per action among ``static`` boxes and ``moving``
objects (random walks of 10 cm per action) scattered over a 20 m floor. Deterministic
in ``seed``. Not a bench itself (``python -m bench`` runs only ``bench_*`` modules).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

ACTIONS = ("left", "straight", "right")


def observations(
    objects: int = 300, actions: int = 100, seed: int = 0, moving_share: float = 1 / 3
) -> pd.DataFrame:
    """The observations table (``step, object, dist, ang, action, behaviour``),
    ``actions + 1`` rows per object (the last action's end is observed)."""
    rng = np.random.default_rng(seed)
    n_moving = round(objects * moving_share)
    names = [f"box{k}" for k in range(objects - n_moving)] + [f"mobile{k}" for k in range(n_moving)]
    moving = np.array([n.startswith("mobile") for n in names])
    pos = rng.uniform(-10.0, 10.0, (objects, 2))
    robot, heading = np.zeros(2), 0.0
    acts = rng.choice(len(ACTIONS), actions + 1)
    rows = []
    for t in range(actions + 1):
        rel = pos - robot
        dist = np.hypot(rel[:, 0], rel[:, 1])
        bearing = np.degrees(np.arctan2(rel[:, 1], rel[:, 0]) - heading)
        ang = (bearing + 180.0) % 360.0 - 180.0
        rows.append(
            pd.DataFrame(
                {
                    "step": t,
                    "object": names,
                    "dist": np.round(dist, 4),
                    "ang": np.round(ang, 3),
                    "action": ACTIONS[acts[t]],
                    "behaviour": np.where(moving, "moving", "static"),
                }
            )
        )
        a = ACTIONS[acts[t]]
        if a == "straight":
            robot = robot + 0.05 * np.array([np.cos(heading), np.sin(heading)])
        else:
            heading += np.radians(30.0 if a == "left" else -30.0)
        pos[moving] += rng.normal(0.0, 0.1, (int(moving.sum()), 2))
    return pd.concat(rows, ignore_index=True)


def write_csv(path: Path, objects: int = 300, actions: int = 100, seed: int = 0) -> Path:
    """The table as an observations CSV log ``ermtrace analyze`` reads."""
    observations(objects, actions, seed).to_csv(path, index=False)
    return path
