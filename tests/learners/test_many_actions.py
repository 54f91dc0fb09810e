"""The paper's learners with 2, 3, 5 and 9 nominal actions (issue 22: the log's own
actions, any number of labels).

Each learner's leave-one-out (its ``loo_proba``, and the engine's GLOO on encoded
learning sets built from an observations table, the arrays path ``analyze`` takes)
equals a literal refit without each example, for every size of action set.
"""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from ermtrace.engine.gloo import gloo
from ermtrace.learners import registry
from ermtrace.learningsets import LearningSets, action_set

from ..engine import literal
from .robot_strategies import literal_loo, robot_sets

LAB_NAMES = [
    "forward",
    "back",
    "turn_left",
    "turn_right",
    "stop",
    "dock",
    "wait",
    "spin",
    "reverse_left",
]
SIZES = (2, 3, 5, 9)


def names(k: int) -> list[str]:
    """k action labels: the paper's three for k = 3, lab names otherwise."""
    return ["left", "straight", "right"] if k == 3 else LAB_NAMES[:k]


def learner(name: str):
    return registry.make(name, random_state=0) if name == "svm" else registry.make(name)


@st.composite
def observations(draw: st.DrawFn, k: int) -> pd.DataFrame:
    """Two objects seen at every step of one run whose actions use all k labels."""
    acts = names(k)
    n = draw(st.integers(k + 2, 16))
    steps = [*acts, *draw(st.lists(st.sampled_from(acts), min_size=n - k, max_size=n - k))]
    order = draw(st.permutations(range(n)))
    action = [steps[i] for i in order]
    rows = []
    for obj in ("box1", "box2"):
        dist = draw(st.lists(st.sampled_from([0.3, 0.5, 0.8, 1.1]), min_size=n, max_size=n))
        ang = draw(
            st.lists(st.sampled_from([-120.0, -30.0, 0.0, 45.0, 150.0]), min_size=n, max_size=n)
        )
        rows += [
            {"step": t, "object": obj, "dist": dist[t], "ang": ang[t], "action": action[t]}
            for t in range(n)
        ]
    return pd.DataFrame(rows)


@pytest.mark.slow
@pytest.mark.parametrize("k", SIZES)
@pytest.mark.parametrize("name", ["c45", "nbc", "svm"])
@settings(max_examples=4, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(data=st.data())
def test_loo_proba_equals_refit_with_k_actions(name: str, k: int, data: st.DataObject) -> None:
    X, y = data.draw(robot_sets(min_size=4, max_size=14 if name == "svm" else 30, actions=names(k)))
    est = learner(name)
    got = est.loo_proba(X, y)
    np.testing.assert_allclose(got, literal_loo(est, X, y), rtol=0, atol=1e-12)


@pytest.mark.slow
@pytest.mark.parametrize("k", SIZES)
@pytest.mark.parametrize("name", ["c45", "nbc", "svm"])
@settings(max_examples=3, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(data=st.data())
def test_engine_gloo_equals_literal_refit_with_k_actions(
    name: str, k: int, data: st.DataObject
) -> None:
    obs = data.draw(observations(k))
    sets = LearningSets.from_observations(obs)
    assert sets.actions == action_set(names(k)) and len(sets.actions) == k
    assert sets.encode()  # the arrays path: the learners' encoded kernels
    est = registry.make_for_engine(name, **({"random_state": 0} if name == "svm" else {}))
    learn = [sets["box1"], sets["box2"]]
    for test in ([sets["box1"]], [sets["box2"], sets["box1"]]):
        got = gloo(est, learn, test, classes=sets.classes).errors
        L = [e for s in learn for e in literal.examples_of(s)]
        T = [e for s in test for e in literal.examples_of(s)]
        want = literal.gloo(learner(name), L, T, list(sets.classes))
        np.testing.assert_allclose(got, want, rtol=0, atol=1e-9)


@pytest.mark.parametrize("k", SIZES)
def test_every_action_value_is_a_branch_or_a_count(k: int) -> None:
    """The action attribute keeps all k values: a model fitted where the label follows
    the action alone predicts each action's own label (not three of them merged)."""
    acts = names(k)
    rng = np.random.default_rng(k)
    action = np.repeat(acts, 8)
    rng.shuffle(action)
    label = np.array(["+" if acts.index(a) % 2 == 0 else "-" for a in action], dtype=object)
    X = pd.DataFrame(
        {
            "dist": rng.uniform(0.2, 1.0, len(action)),
            "ang": rng.uniform(-180, 180, len(action)),
            "action": pd.Categorical(action, categories=acts),
        }
    )
    for name in ("c45", "nbc", "svm"):
        model = learner(name).fit(X, label)
        probe = X.drop_duplicates("action").reset_index(drop=True)
        want = ["+" if acts.index(a) % 2 == 0 else "-" for a in probe["action"]]
        assert list(model.predict(probe)) == want, name
