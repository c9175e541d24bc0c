"""The one metrics-table formatter (tools/test.py, tools/eval_kitti.py): layout and every value in its cell."""
import math

from rgd3d_plugin.evaluation import kitti_eval
from rgd3d_plugin.evaluation.metrics_table import format_metric_tables
from rgd3d_plugin.testing.synthetic_annos import make_synthetic_annos


def _parse(text):
    """{table: {row: {column: text}}} read back from the printed tables (rows may hold spaces)."""
    tables, table, columns = {}, None, None
    for line in text.splitlines():
        if not line.startswith("  "):
            table, columns = line, None
            tables[table] = {}
        elif columns is None:
            columns = line.split()[1:]
        else:
            row = line.split()
            name = " ".join(row[:len(row) - len(columns)])
            tables[table][name] = dict(zip(columns, row[len(row) - len(columns):]))
    return tables


def test_metric_tables_layout():
    text = format_metric_tables({"vod/entire_area/Car_3d": 51.234, "vod/entire_area/Car_bev": 60.0,
                                 "vod/entire_area/mAP_3d": 20.5, "vod/roi/Car_3d": 70.0, "loss": 1.5})
    lines = text.splitlines()
    assert lines[0] == "vod/entire_area"
    assert lines[1].split() == ["class", "3d", "bev"]
    assert lines[2].split() == ["Car", "51.23", "60.00"]
    assert lines[3].split() == ["mAP", "20.50", "-"]
    assert lines[4:7] == ["vod/roi", "  class" + " " * 7 + f"{'3d':>12}", "  Car" + " " * 9 + f"{70.0:>12.2f}"]
    assert lines[-1] == "loss: 1.5"


def test_kitti_eval_output_and_the_runners_flat_dict_print_the_same_tables():
    gt, dt = make_synthetic_annos(5, seed=2)
    nested = kitti_eval(gt, dt, protocol="vod")
    flat = {f"vod/{region}/{k}": v for region, row in nested.items() for k, v in row.items()}
    assert format_metric_tables(nested, prefix="vod") == format_metric_tables(flat)
    tables = _parse(format_metric_tables(flat))
    assert list(tables) == ["vod/entire_area", "vod/roi"]
    for region, row in nested.items():
        for key, value in row.items():
            cls, metric = key.rsplit("_", 1)
            assert tables[f"vod/{region}"][cls][metric] == f"{value:.2f}"


def test_tj4d_rows_are_class_and_overlap_columns_metric_and_level():
    gt, dt = make_synthetic_annos(5, seed=6)
    for frame in gt + dt:  # cars become trucks, so that the trucks' cells are not all zero
        frame["name"][frame["name"] == "Car"] = "Truck"
    result = kitti_eval(gt, dt, protocol="tj4d")
    text = format_metric_tables(result, prefix="tj4d")
    tables = _parse(text)
    assert list(tables) == ["tj4d"]
    rows = tables["tj4d"]
    assert list(rows) == [f"{c} {t}" for c in ("Car", "Pedestrian", "Cyclist", "Truck") for t in ("strict", "loose")
                          ] + ["mAP"]
    assert list(rows["Car strict"]) == [f"{m}_{lv}" for m in ("3d", "bev") for lv in ("easy", "moderate", "hard")]
    for key, value in result.items():
        cls, rest = key.split("_", 1)
        parts = rest.split("_")
        row = cls if len(parts) == 2 else f"{cls} {parts[2]}"
        assert rows[row][f"{parts[0]}_{parts[1]}"] == f"{value:.2f}", key


def test_class_names_with_underscores_missing_cells_nan_and_other_keys():
    text = format_metric_tables({"Person_sitting_3d_easy": 12.345, "Car_bev_hard": float("nan"),
                                 "kitti/time_s": 3.5, "mAP": 1.0})
    lines = text.splitlines()  # a table of keys without a region has no title line
    assert lines[0].split() == ["class", "3d_easy", "bev_hard"]
    assert lines[1].split() == ["Person_sitting", "12.35", "-"]
    assert lines[2].split() == ["Car", "-", "nan"]
    assert lines[3:] == ["kitti/time_s: 3.5", "mAP: 1.0"]
    assert math.isnan(float(lines[2].split()[2]))
