"""The synthetic teacher [JW03, Sec. 3.4, 5.5]."""

import numpy as np
import pytest

from amd.core.teacher import SyntheticTeacher


def _teacher(**kw):
    return SyntheticTeacher(np.array([0.5, 0.5]), **kw)


def test_good_within_beta_step():
    t = _teacher(beta=1.0)
    point = np.array([[0.0, 0.0]])
    assert t.true_reward(point, np.array([[0.5, 0.6]]), np.array([0.1]))[0] == 1
    assert t.true_reward(point, np.array([[0.5, 0.61]]), np.array([0.1]))[0] == 0  # closer, not within


def test_bad_when_not_closer():
    t = _teacher()
    point = np.array([[0.5, 0.75]])
    assert t.true_reward(point, np.array([[0.5, 0.875]]), np.array([0.01]))[0] == -1
    assert t.true_reward(point, np.array([[0.5, 0.25]]), np.array([0.01]))[0] == -1  # equally far
    lenient = _teacher(not_better_is_bad=False)
    assert lenient.true_reward(point, np.array([[0.5, 0.25]]), np.array([0.01]))[0] == 0


def test_fallback_radius_for_learners_without_step():
    t = _teacher(fallback_radius=0.05)
    assert t.true_reward(np.zeros((1, 2)), np.array([[0.5, 0.54]]), None)[0] == 1
    with pytest.raises(ValueError, match="fallback_radius"):
        _teacher().true_reward(np.zeros((1, 2)), np.array([[0.5, 0.54]]), None)


@pytest.mark.parametrize("target", [[0.5, 1.5], [np.nan, 0.5], [[[0.5]]]])
def test_bad_target(target):
    with pytest.raises(ValueError, match="target"):
        SyntheticTeacher(np.array(target))


@pytest.mark.parametrize("kw, name", [({"error_rate": 1.2}, "error_rate"), ({"beta": 0.0}, "beta"),
                                      ({"error_model": "flip"}, "error_model")])
def test_bad_options(kw, name):
    with pytest.raises(ValueError, match=name):
        _teacher(**kw)


def test_wrong_point_dimension():
    with pytest.raises(ValueError, match="shape"):
        _teacher().distance(np.zeros((1, 3)))
