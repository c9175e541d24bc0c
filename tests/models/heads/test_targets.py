"""CenterPoint target assignment against a per-object loop reference written from the definition."""
import math

import numpy as np
import pytest
import torch

from rgd3d_plugin.models.heads.centerpoint_targets import centerpoint_targets, gaussian_radius

CFG = dict(feature_size=(24, 20), pc_range=[0.0, -3.2, -3.0, 7.68, 3.2, 2.0], voxel_size=[0.16, 0.16],
           out_size_factor=2, gaussian_overlap=0.1, min_radius=2, max_objs=6, norm_bbox=True)


def radius_reference(h, w, overlap):
    """The three CenterNet roots in mmdet3d's (b + sqrt(disc)) / 2 form."""
    r1 = ((h + w) + math.sqrt((h + w) ** 2 - 4 * w * h * (1 - overlap) / (1 + overlap))) / 2
    r2 = (2 * (h + w) + math.sqrt((2 * (h + w)) ** 2 - 16 * (1 - overlap) * w * h)) / 2
    a3, b3, c3 = 4 * overlap, -2 * overlap * (h + w), (overlap - 1) * w * h
    r3 = (b3 + math.sqrt(b3 ** 2 - 4 * a3 * c3)) / 2
    return min(r1, r2, r3)


def targets_reference(boxes_per_frame, labels_per_frame, class_ids, cfg):
    """mmdet3d's get_targets_single, one object at a time: the task's boxes class by class, slot = rank."""
    w_map, h_map = cfg["feature_size"]
    cell = cfg["voxel_size"][0] * cfg["out_size_factor"]
    b = len(boxes_per_frame)
    width = max((len(bx) for boxes in boxes_per_frame for bx in boxes), default=7)
    heat = np.zeros((b, len(class_ids), h_map, w_map))
    anno = np.zeros((b, cfg["max_objs"], 8 if width == 7 else 10))
    ind = np.zeros((b, cfg["max_objs"]), dtype=np.int64)
    mask = np.zeros((b, cfg["max_objs"]), dtype=bool)
    for fi, (boxes, labels) in enumerate(zip(boxes_per_frame, labels_per_frame)):
        task_boxes = [(bx, cls) for cls, cid in enumerate(class_ids) for bx, lab in zip(boxes, labels) if lab == cid]
        for k, (bx, cls) in enumerate(task_boxes[:cfg["max_objs"]]):
            x, y, z, dx, dy, dz, yaw = [float(v) for v in bx[:7]]
            width, length = dx / cell, dy / cell
            if not (width > 0 and length > 0):
                continue
            r = max(cfg["min_radius"], int(radius_reference(length, width, cfg["gaussian_overlap"])))
            cx, cy = (x - cfg["pc_range"][0]) / cell, (y - cfg["pc_range"][1]) / cell
            ix, iy = int(cx), int(cy)
            if not (0 <= ix < w_map and 0 <= iy < h_map):
                continue
            sigma = (2 * r + 1) / 6
            for yy in range(iy - r, iy + r + 1):
                for xx in range(ix - r, ix + r + 1):
                    if 0 <= yy < h_map and 0 <= xx < w_map:
                        g = math.exp(-((xx - ix) ** 2 + (yy - iy) ** 2) / (2 * sigma ** 2))
                        heat[fi, cls, yy, xx] = max(heat[fi, cls, yy, xx], g)
            ind[fi, k] = iy * w_map + ix
            mask[fi, k] = True
            anno[fi, k] = [cx - ix, cy - iy, z + dz / 2, math.log(dx), math.log(dy), math.log(dz),
                           math.sin(yaw), math.cos(yaw), *[float(v) for v in bx[7:]]]
    return heat, anno, ind, mask


def random_frame(rng, n, velocity=False):
    x = rng.uniform(-0.5, 8.5, n)
    y = rng.uniform(-3.5, 3.5, n)
    z = rng.uniform(-2, 0, n)
    dims = rng.uniform(0.3, 4.5, (n, 3))
    yaw = rng.uniform(-math.pi, math.pi, n)
    boxes = np.column_stack([x, y, z, dims, yaw] + ([rng.normal(0, 3, (n, 2))] if velocity else []))
    return torch.from_numpy(boxes).float(), torch.from_numpy(rng.integers(0, 3, n))


def test_gaussian_radius_matches_reference():
    h = torch.tensor([1.0, 2.5, 7.0, 12.0, 0.5], dtype=torch.float64)
    w = torch.tensor([3.0, 2.5, 1.0, 30.0, 0.5], dtype=torch.float64)
    got = gaussian_radius(h, w, 0.1)
    for i in range(5):
        assert got[i].item() == pytest.approx(radius_reference(h[i].item(), w[i].item(), 0.1), rel=1e-12)


@pytest.mark.parametrize("seed, velocity", [(0, False), (1, False), (2, False), (3, True)])
def test_targets_match_loop_reference(seed, velocity):
    rng = np.random.default_rng(seed)
    # An empty frame in the middle; > max_objs in one, so the class-by-class order decides who gets a slot.
    frames = [random_frame(rng, n, velocity) for n in (9, 0, 4)]
    boxes = [f[0] for f in frames]
    labels = [f[1] for f in frames]
    task_ids = [[0], [1, 2]]
    got = centerpoint_targets(boxes, labels, task_ids, **CFG)
    for ids, tgt in zip(task_ids, got):
        heat, anno, ind, mask = targets_reference([b.double().numpy() for b in boxes],
                                                  [lab.tolist() for lab in labels], ids, CFG)
        np.testing.assert_allclose(tgt.heatmap.numpy(), heat, rtol=1e-5, atol=1e-6)
        np.testing.assert_array_equal(tgt.mask.numpy(), mask)
        np.testing.assert_array_equal(tgt.ind.numpy()[mask], ind[mask])
        np.testing.assert_allclose(tgt.anno_box.numpy()[mask], anno[mask], rtol=1e-5, atol=1e-5)
        assert tgt.heatmap.shape == (3, len(ids), 20, 24) and tgt.anno_box.shape[-1] == (10 if velocity else 8)


def test_overlapping_objects_max_compose_and_peaks_are_one():
    boxes = torch.tensor([[2.0, 0.0, -1.0, 4.0, 1.8, 1.5, 0.0], [2.3, 0.2, -1.0, 4.0, 1.8, 1.5, 0.0]])
    tgt = centerpoint_targets([boxes], [torch.tensor([0, 0])], [[0]], **CFG)[0]
    assert int(tgt.heatmap.eq(1).sum()) == 2
    assert tgt.mask.sum() == 2 and tgt.ind[0, 0] != tgt.ind[0, 1]
    assert tgt.heatmap.max() == 1.0


def test_slots_are_filled_class_by_class():
    """mmdet3d orders a task's boxes by class first: a Cyclist listed before a Pedestrian still comes after it."""
    cyclist = [2.0, 0.0, -1.0, 1.8, 0.6, 1.7, 0.0]
    pedestrian = [5.0, 1.0, -1.0, 0.6, 0.6, 1.7, 0.0]
    boxes = torch.tensor([cyclist, pedestrian, cyclist[:1] + [-1.0] + cyclist[2:]])
    tgt = centerpoint_targets([boxes], [torch.tensor([2, 1, 2])], [[1, 2]], **dict(CFG, max_objs=2))[0]
    # slot 0: the Pedestrian (class 1); slot 1: the first Cyclist; the second Cyclist gets no slot.
    assert tgt.labels.tolist() == [[1, 2]] and tgt.mask.tolist() == [[True, True]]
    cell = lambda x, y: int((y + 3.2) / 0.32) * 24 + int(x / 0.32)  # noqa: E731
    assert tgt.ind.tolist() == [[cell(5.0, 1.0), cell(2.0, 0.0)]]
    assert int(tgt.heatmap[0, 1].eq(1).sum()) == 1  # only the Cyclist that got a slot is drawn
