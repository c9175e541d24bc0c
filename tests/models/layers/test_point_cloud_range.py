"""resolve_point_cloud_range: the range under mmdet3d's name or the authors' alias, as 6 floats."""
import pytest

from rgd3d_plugin.models.layers import resolve_point_cloud_range

RANGE = [0.0, -1.0, -2.0, 3.0, 4.0, 5.0]


def test_either_name_gives_six_floats():
    assert resolve_point_cloud_range([0, -1, -2, 3, 4, 5], None) == RANGE
    alias = resolve_point_cloud_range(None, (0, -1, -2, 3, 4, 5))
    assert alias == RANGE and all(type(v) is float for v in alias)
    assert resolve_point_cloud_range(None, None, required=False) is None


def test_refusals_name_the_problem():
    with pytest.raises(ValueError, match=r"^give point_cloud_range or its alias pc_range, not both$"):
        resolve_point_cloud_range(RANGE, RANGE)
    with pytest.raises(ValueError, match=r"^point_cloud_range \(or its alias pc_range\) is required: "):
        resolve_point_cloud_range(None, None)
    with pytest.raises(ValueError, match=r"^point_cloud_range must have 6 values, got \[0, 1, 2, 3, 4\]$"):
        resolve_point_cloud_range(None, [0, 1, 2, 3, 4])
