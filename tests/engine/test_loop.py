"""LEARNING-LOOP replay: slices, scoring, parallel determinism, prequential mode."""

from __future__ import annotations

import json

import pytest

from ermtrace.engine.loop import prequential_scores, replay, slice_points
from ermtrace.learners import make
from ermtrace.learningsets import LearningSets
from tests.synthetic import robot_like_table, robot_like_test_set


@pytest.fixture(scope="module")
def sets():
    return LearningSets.from_table(robot_like_table(3, 3, 20, seed=4))


def learner():
    return make("sklearn:sklearn.tree.DecisionTreeClassifier", random_state=0, max_depth=3)


def test_slice_points():
    assert slice_points(23, 5) == [5, 10, 15, 20]
    assert slice_points(4, 5) == []
    assert slice_points(100, 5, actions=[10, 5, 10]) == [5, 10]
    with pytest.raises(ValueError):
        slice_points(10, 0)


@pytest.mark.long  # make test-long and CI (.ci/run); make test leaves it out
@pytest.mark.slow
def test_replay_results_identical_for_any_n_jobs(sets):
    test = robot_like_test_set(150)
    one = replay(sets, learner(), u=5, test=test, n_jobs=1)
    two = replay(sets, learner(), u=5, test=test, n_jobs=2)
    assert one.to_dict() == two.to_dict()
    assert [s.strategy for s in one.slices[:4]] == ["NoMerging", "MergeAll", "Oracle", "ERM"]
    assert [s.actions for s in one.slices[::4]] == [5, 10, 15, 20]
    json.dumps(one.to_dict(timing=True))  # JSON-ready


def test_slices_are_independent_and_complete(sets):
    res = replay(sets, learner(), ["ERM", "MergeAll"], u=10, test=robot_like_test_set(100))
    assert (
        res.strategies == ["ERM", "MergeAll"] and res.total_actions == 20 and res.test == "test set"
    )
    for s in res.slices:
        assert s.sizes == {o: s.actions for o in sets.ids}  # every object fully observed
        assert set(s.models) == set(s.group_ids)
        assert s.score is not None and set(s.ca) == set(sets.ids)
        assert s.box_average is not None and s.score.averaged_over == "static"
        if s.strategy == "ERM":
            assert s.record is not None and s.record.sizes == s.sizes
        else:
            assert s.record is None
    curve = res.curve("MergeAll")
    assert [a for a, _ in curve] == [10, 20]
    frame = res.to_frame()
    assert list(frame.columns) == ["actions", "strategy", "box_average", "prequential", "n_groups"]


def test_no_behaviours_no_oracle_by_default():
    plain = LearningSets.from_table(robot_like_table(2, 1, 10, seed=1).drop(columns=["behaviour"]))
    res = replay(plain, learner(), u=5)
    assert res.strategies == ["NoMerging", "MergeAll", "ERM"]
    assert all(s.score is None for s in res.slices)


@pytest.mark.long  # make test-long and CI (.ci/run); make test leaves it out
def test_prequential_mode_scores_the_next_u_steps(sets):
    res = replay(sets, learner(), ["NoMerging", "ERM"], u=5, test="prequential")
    assert res.test == "prequential"
    first = res.slices[0]
    direct = prequential_scores(sets, first, 5)
    assert first.prequential.ca == direct.ca
    # the last slice has no next steps
    last = res.for_strategy("ERM")[-1]
    assert last.actions == 20 and last.prequential.box_average is None
    assert all(v is None for v in last.prequential.ca.values())
    assert res.curve("ERM", prequential=True)[0][1] is not None
    with pytest.raises(ValueError):
        replay(sets, learner(), u=5, test="tomorrow")


def test_kfold_option_reaches_erm(sets):
    res = replay(sets, learner(), ["ERM"], u=10, gloo_folds=3, seed=1)
    assert res.gloo == "3-fold (seed 1)"
    assert res.slices[0].record.gloo == "3-fold (seed 1)"
