"""The `point_cloud_range` argument and its authors' alias `pc_range`."""
from typing import List, Optional, Sequence


def resolve_point_cloud_range(point_cloud_range: Optional[Sequence[float]], pc_range: Optional[Sequence[float]],
                              required: bool = True) -> Optional[List[float]]:
    """The range given under either name, as 6 floats [x_min, y_min, z_min, x_max, y_max, z_max].

    Args:
        point_cloud_range: the mmdet3d name.
        pc_range: the authors' alias.
        required: raise when neither is given (else return None).

    Raises:
        ValueError: both names given, neither given while required, or not 6 values.
    """
    if point_cloud_range is not None and pc_range is not None:
        raise ValueError("give point_cloud_range or its alias pc_range, not both")
    value = point_cloud_range if point_cloud_range is not None else pc_range
    if value is None:
        if required:
            raise ValueError("point_cloud_range (or its alias pc_range) is required: "
                             "[x_min, y_min, z_min, x_max, y_max, z_max]")
        return None
    if len(value) != 6:
        raise ValueError(f"point_cloud_range must have 6 values, got {list(value)!r}")
    return [float(v) for v in value]
