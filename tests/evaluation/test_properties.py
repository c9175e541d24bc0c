"""Property tests: AP stays in its range and does not fall when a false positive is removed.

AP is NaN where the devkits divide 0 by 0 (a threshold at which every counting detection was taken
by an ignored object; test_hand_cases.py builds one): the properties hold for every number.
"""
import math

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from rgd3d_plugin.evaluation import kitti_eval

NAMES = ("Car", "Pedestrian", "Cyclist", "DontCare")
UPPER = {"vod": 100.0, "kitti": 100.0, "tj4d": 102.5}  # TJ4D's 41-sum / 40 reaches 102.5


@st.composite
def objects(draw, max_n, with_score):
    """Objects on a coarse grid (so overlaps, ties and partial overlaps are common)."""
    n = draw(st.integers(0, max_n))
    cell = st.sampled_from([-2.0, -1.0, 0.0, 1.0, 2.0])
    loc = [(draw(cell), 1.5, 10.0 + 2 * draw(cell) + draw(st.sampled_from([0.0, 0.3]))) for _ in range(n)]
    dims = [(draw(st.sampled_from([0.8, 2.0, 4.0])), 1.5, draw(st.sampled_from([0.8, 1.8]))) for _ in range(n)]
    height = [draw(st.sampled_from([20.0, 39.5, 40.0, 41.0, 80.0])) for _ in range(n)]
    anno = dict(name=np.array([draw(st.sampled_from(NAMES[:3] if with_score else NAMES)) for _ in range(n)], dtype=str),
                truncated=np.array([draw(st.sampled_from([0.0, 0.2, 0.6])) for _ in range(n)]),
                occluded=np.array([draw(st.integers(0, 2)) for _ in range(n)], dtype=np.int64),
                alpha=np.zeros(n), bbox=np.array([[0.0, 100.0, 50.0, 100.0 + h] for h in height]).reshape(n, 4),
                dimensions=np.array(dims).reshape(n, 3), location=np.array(loc).reshape(n, 3),
                rotation_y=np.array([draw(st.sampled_from([0.0, 0.4, np.pi / 2])) for _ in range(n)]),
                score=np.array([draw(st.floats(0.0, 1.0)) for _ in range(n)]) if with_score else np.zeros(n))
    return anno


scenes = st.lists(st.tuples(objects(8, False), objects(10, True)), min_size=1, max_size=3)


def _values(result):
    return {f"{k}/{kk}": vv for k, v in result.items() for kk, vv in v.items()} if isinstance(
        next(iter(result.values())), dict) else result


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(scenes, st.sampled_from(["vod", "tj4d", "kitti"]))
def test_ap_stays_in_range(scene, protocol):
    gt, dt = [s[0] for s in scene], [s[1] for s in scene]
    for key, value in _values(kitti_eval(gt, dt, protocol=protocol)).items():
        assert math.isnan(value) or 0.0 <= value <= UPPER[protocol] + 1e-9, (key, value)


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(scenes, st.sampled_from(["vod", "tj4d", "kitti"]), st.floats(0.0, 1.0), st.integers(0, 2),
       st.sampled_from(["Car", "Pedestrian", "Cyclist"]))
def test_removing_a_false_positive_never_lowers_ap(scene, protocol, score, at, name):
    gt, dt = [s[0] for s in scene], [s[1] for s in scene]
    at = at % len(dt)
    # a detection that overlaps nothing: 200 m away, 80 px tall
    fp = dict(name=np.array([name]), truncated=np.zeros(1), occluded=np.zeros(1, dtype=np.int64), alpha=np.zeros(1),
              bbox=np.array([[0.0, 100.0, 50.0, 180.0]]), dimensions=np.array([[4.0, 1.5, 1.8]]),
              location=np.array([[0.0, 1.5, 200.0]]), rotation_y=np.zeros(1), score=np.array([score]))
    with_fp = list(dt)
    with_fp[at] = {k: np.concatenate([dt[at][k], fp[k]]) for k in fp}
    before = _values(kitti_eval(gt, with_fp, protocol=protocol))
    after = _values(kitti_eval(gt, dt, protocol=protocol))
    for key in before:
        if not (math.isnan(before[key]) or math.isnan(after[key])):
            assert after[key] >= before[key] - 1e-9, (key, before[key], after[key])
