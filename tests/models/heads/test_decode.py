"""Top-K decoding and circle NMS against loop references."""
import math

import numpy as np
import torch

from rgd3d_plugin.models.heads.bbox_coder import CenterPointBBoxCoder
from rgd3d_plugin.models.heads.nms import circle_nms


def circle_nms_reference(centers, scores, thresh, post_max_size):
    """mmdet3d's greedy loop: visit by descending score, suppress later ones within the squared distance."""
    order = sorted(range(len(scores)), key=lambda i: -scores[i])
    suppressed = set()
    keep = []
    for pos, i in enumerate(order):
        if i in suppressed:
            continue
        keep.append(i)
        for j in order[pos + 1:]:
            d2 = (centers[i][0] - centers[j][0]) ** 2 + (centers[i][1] - centers[j][1]) ** 2
            if d2 <= thresh:
                suppressed.add(j)
    return keep[:post_max_size]


def test_circle_nms_matches_greedy_loop():
    rng = np.random.default_rng(0)
    b, k = 3, 120
    centers = torch.from_numpy(rng.uniform(0, 10, (b, k, 2)))
    scores = torch.from_numpy(np.sort(rng.uniform(size=(b, k)), axis=1)[:, ::-1].copy())
    valid = torch.from_numpy(rng.uniform(size=(b, k)) > 0.2)
    for thresh, post in ((0.85, 100), (4.0, 10), (0.3, 500)):
        keep = circle_nms(centers, valid, thresh, post)
        for i in range(b):
            idx = np.nonzero(valid[i].numpy())[0]
            ref = circle_nms_reference(centers[i, idx].tolist(), scores[i, idx].tolist(), thresh, post)
            np.testing.assert_array_equal(np.nonzero(keep[i].numpy())[0], np.sort(idx[ref]))


def test_circle_nms_chain_needs_order():
    # a suppresses b, so b can not suppress c: greedy keeps a and c.
    centers = torch.tensor([[[0.0, 0.0], [0.9, 0.0], [1.8, 0.0]]])
    keep = circle_nms(centers, torch.ones(1, 3, dtype=torch.bool), 1.0, 10)
    assert keep.tolist() == [[True, False, True]]


def decode_reference(heat, rot, hei, dim, reg, coder):
    """Per frame: rank all (class, cell) scores, decode each of the top K, filter."""
    b, c, h, w = heat.shape
    out = []
    for fi in range(b):
        cands = sorted(((heat[fi, ci, y, x], ci, y, x) for ci in range(c) for y in range(h) for x in range(w)),
                       key=lambda t: -t[0])[:coder.max_num]
        rows = []
        for s, ci, y, x in cands:
            bx = (x + reg[fi, 0, y, x]) * coder.out_size_factor * coder.voxel_size[0] + coder.pc_range[0]
            by = (y + reg[fi, 1, y, x]) * coder.out_size_factor * coder.voxel_size[1] + coder.pc_range[1]
            box = [bx, by, hei[fi, 0, y, x], *dim[fi, :, y, x], math.atan2(rot[fi, 0, y, x], rot[fi, 1, y, x])]
            lo, hi = coder.post_center_range[:3], coder.post_center_range[3:]
            ok = s > coder.score_threshold and all(lo[i] <= box[i] <= hi[i] for i in range(3))
            rows.append((box, s, ci, ok))
        out.append(rows)
    return out


def test_decode_matches_loop():
    rng = np.random.default_rng(1)
    b, c, h, w = 2, 2, 6, 7
    heat = rng.uniform(size=(b, c, h, w))
    rot = rng.normal(size=(b, 2, h, w))
    hei = rng.normal(size=(b, 1, h, w))
    dim = rng.uniform(0.5, 4, size=(b, 3, h, w))
    reg = rng.uniform(size=(b, 2, h, w))
    coder = CenterPointBBoxCoder(pc_range=[0.0, -1.0], out_size_factor=2, voxel_size=[0.16, 0.16],
                                 post_center_range=[0.3, -1.0, -0.5, 1.8, 1.0, 5.0], max_num=30,
                                 score_threshold=0.3, code_size=7)
    t = lambda a: torch.from_numpy(a)  # noqa: E731
    got = coder.decode(t(heat), t(rot[:, :1]), t(rot[:, 1:]), t(hei), t(dim), t(reg))
    ref = decode_reference(heat, rot, hei, dim, reg, coder)
    for fi in range(b):
        np.testing.assert_allclose(got["bboxes"][fi].numpy(), np.array([r[0] for r in ref[fi]]), rtol=1e-12)
        np.testing.assert_allclose(got["scores"][fi].numpy(), [r[1] for r in ref[fi]])
        np.testing.assert_array_equal(got["labels"][fi].numpy(), [r[2] for r in ref[fi]])
        np.testing.assert_array_equal(got["mask"][fi].numpy(), [r[3] for r in ref[fi]])
        assert 0 < got["mask"][fi].sum() < 30  # both filters act on this data
