"""Plain-text tables of the evaluator's output, for tools/test.py and tools/eval_kitti.py.

A key `[prefix/][region/]<Class>_<metric>[_<level>][_<tag>]` (metric `3d` or `bev`) goes to the table of
`prefix/region`, in the row `<Class> <tag>` and the column `<metric>_<level>`: `vod/entire_area/Car_3d`,
`tj4d/Pedestrian_bev_moderate_loose`, `kitti/Person_sitting_3d_easy`, `tj4d/mAP_3d_hard`.
"""
from typing import Dict, List, Mapping, Optional, Tuple

_METRIC_TOKENS = ("3d", "bev")
_MIN_WIDTH = 12


def _flatten(metrics: Mapping, prefix: str) -> Dict[str, object]:
    """Nested dicts (the 'vod' regions of `kitti_eval`) joined with '/' into one level of keys."""
    flat = {}
    for key, value in metrics.items():
        path = f"{prefix}/{key}" if prefix else str(key)
        if isinstance(value, Mapping):
            flat.update(_flatten(value, path))
        else:
            flat[path] = value
    return flat


def _cell(key: str) -> Optional[Tuple[str, str, str]]:
    """(table, row, column) of a metric key, or None when it has no `3d` / `bev` part."""
    table, _, name = key.rpartition("/")
    parts = name.split("_")
    at = next((i for i, p in enumerate(parts) if p in _METRIC_TOKENS), None)
    if not at:  # no metric token, or no class name before it
        return None
    row = " ".join(["_".join(parts[:at])] + parts[at + 2:])
    column = "_".join(parts[at:at + 2])
    return table, row, column


def format_metric_tables(metrics: Mapping, prefix: str = "") -> str:
    """One table per region: a row per class (and overlap tag), a column per metric and level (AP in percent).

    Args:
        metrics: the evaluator's flat dict (`{'vod/entire_area/Car_3d': 51.2, ...}`, as the Runner returns
            it) or `kitti_eval`'s output (nested for 'vod'). Keys without a `3d` / `bev` part are listed
            after the tables as `key: value`.
        prefix: put before every key, e.g. the protocol name for `kitti_eval`'s output.

    Returns:
        The tables as text, rows and columns in the order the keys first name them, 2 decimals; a
        missing cell is '-'.
    """
    tables: Dict[str, Dict[str, Dict[str, float]]] = {}
    other: List[str] = []
    for key, value in _flatten(metrics, prefix).items():
        cell = _cell(key)
        if cell is None:
            other.append(f"{key}: {value}")
            continue
        table, row, column = cell
        tables.setdefault(table, {}).setdefault(row, {})[column] = float(value)
    blocks = []
    for table, rows in tables.items():
        columns = list(dict.fromkeys(c for r in rows.values() for c in r))
        label = max(_MIN_WIDTH, *(len(r) for r in rows))
        width = max(_MIN_WIDTH, *(len(c) + 2 for c in columns))
        lines = [table] if table else []
        lines.append(f"  {'class':<{label}}" + "".join(f"{c:>{width}}" for c in columns))
        for name, values in rows.items():
            cells = (f"{values[c]:>{width}.2f}" if c in values else f"{'-':>{width}}" for c in columns)
            lines.append(f"  {name:<{label}}" + "".join(cells))
        blocks.append("\n".join(lines))
    return "\n".join(blocks + other)
