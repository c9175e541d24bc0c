"""RadarGaussianDet3D with a tiny encoder: loss / predict / tensor modes, the head's loss assembly against
independent computations, empty and degenerate inputs."""
import logging
import math

import pytest
import torch

from rgd3d_plugin.models.heads import center_head
from rgd3d_plugin.registry import MODELS
from tests.models.det_helpers import make_sample, random_points, tiny_model_cfg

CAR = [3.0, 0.5, -1.0, 4.0, 1.8, 1.5, 0.4]
PED = [6.0, -2.0, -1.0, 0.6, 0.6, 1.7, -1.0]


def build(**kw):
    torch.manual_seed(0)
    model = MODELS.build(tiny_model_cfg(**kw))
    model.init_weights()
    return model


def batch(points, samples):
    return dict(inputs=dict(points=points), data_samples=samples)


def test_loss_predict_tensor_modes():
    model = build()
    gen = torch.Generator().manual_seed(0)
    data = model.data_preprocessor(batch([random_points(50, gen), random_points(30, gen)],
                                         [make_sample([CAR, PED], [0, 1]), make_sample([PED], [2])]), True)
    losses = model(**data, mode="loss")
    assert set(losses) == {f"task{t}.{k}" for t in (0, 1) for k in ("loss_heatmap", "loss_bbox", "loss_gaussian")}
    assert all(torch.isfinite(v) and v.requires_grad for v in losses.values())
    sum(losses.values()).backward()
    model.eval()
    with torch.no_grad():
        outs = model(**data, mode="tensor")
        preds = model(**data, mode="predict")
    assert [tuple(o["heatmap"].shape) for o in outs] == [(2, 1, 32, 32), (2, 2, 32, 32)]
    for sample in preds:
        p = sample.pred_instances_3d
        k = p.bboxes_3d.shape[0]
        assert p.bboxes_3d.shape == (k, 7) and p.scores_3d.shape == (k,) and p.labels_3d.dtype == torch.long
        assert torch.all(p.scores_3d > 0.1) and torch.all((p.labels_3d >= 0) & (p.labels_3d < 3))
        assert torch.all((p.bboxes_3d[:, 6] >= -math.pi) & (p.bboxes_3d[:, 6] < math.pi))
    with pytest.raises(ValueError, match="mode must be"):
        model(**data, mode="bad")


def test_batched_prediction_equals_single_frame():
    model = build().eval()
    gen = torch.Generator().manual_seed(1)
    pts = [random_points(40, gen), random_points(25, gen)]
    samples = [make_sample([], []), make_sample([], [])]
    with torch.no_grad():
        both = model(**batch(pts, samples), mode="predict")
        singles = [model(**batch([p], [make_sample([], [])]), mode="predict")[0] for p in pts]
    for a, b in zip(both, singles):
        torch.testing.assert_close(a.pred_instances_3d.bboxes_3d, b.pred_instances_3d.bboxes_3d)
        torch.testing.assert_close(a.pred_instances_3d.scores_3d, b.pred_instances_3d.scores_3d)


def test_head_prediction_z_bottom_and_labels():
    head = build().pts_bbox_head
    b, h, w = 1, 32, 32
    preds = []
    for num_cls in (1, 2):
        heat = torch.full((b, num_cls, h, w), -10.0)
        preds.append(dict(reg=torch.full((b, 2, h, w), 0.5), height=torch.full((b, 1, h, w), 0.25),
                          dim=torch.log(torch.tensor([4.0, 2.0, 1.5])).view(1, 3, 1, 1).expand(b, 3, h, w),
                          rot=torch.tensor([1.0, 0.0]).view(1, 2, 1, 1).expand(b, 2, h, w), heatmap=heat))
    preds[1]["heatmap"][0, 1, 10, 20] = 5.0  # one Cyclist at cell (x=20, y=10)
    (res,) = head.predict_by_feat(preds)
    assert res.labels_3d.tolist() == [2]
    x = (20 + 0.5) * 0.32 + 0.0
    y = (10 + 0.5) * 0.32 - 5.12
    torch.testing.assert_close(res.bboxes_3d[0], torch.tensor([x, y, 0.25 - 0.75, 4.0, 2.0, 1.5, math.pi / 2]))


def _focal_sum(p, t):
    """The Gaussian focal loss summed over a heatmap, from its definition (alpha 2, gamma 4; CenterPoint):
    -(1 - p)^2 log p at the peaks (t == 1), -(1 - t)^4 p^2 log(1 - p) everywhere."""
    peaks = t == 1
    return -((1 - p[peaks]) ** 2 * p[peaks].log()).sum() - ((1 - t) ** 4 * p ** 2 * (1 - p).log()).sum()


def _box_gaussian(box, a):
    """A box [7] (x, y, z, dx, dy, dz, yaw) as N(mu, Sigma): mu its centre, Sigma = R diag(size / 2a)^2 R^T."""
    c, s = box[6].cos(), box[6].sin()
    zero, one = torch.zeros_like(c), torch.ones_like(c)
    rot = torch.stack([torch.stack([c, -s, zero]), torch.stack([s, c, zero]), torch.stack([zero, zero, one])])
    return box[:3], rot @ torch.diag((box[3:6] / (2 * a)) ** 2) @ rot.T


def _gaussian_kl(pred, target, a):
    """KL(N_pred || N_target) of two boxes [7], from the closed form for two multivariate normals."""
    (mu_p, cov_p), (mu_t, cov_t) = _box_gaussian(pred, a), _box_gaussian(target, a)
    inv_t = torch.linalg.inv(cov_t)
    d = mu_p - mu_t
    return 0.5 * (d @ inv_t @ d + torch.trace(inv_t @ cov_p) + torch.logdet(cov_t) - torch.logdet(cov_p) - 3)


def test_head_losses_match_independent_computation():
    model = build()
    head = model.pts_bbox_head
    gen = torch.Generator().manual_seed(2)
    preds = [{k: torch.randn(2, c, 32, 32, generator=gen, dtype=torch.float64)
              for k, c in dict(reg=2, height=1, dim=3, rot=2, heatmap=n).items()} for n in (1, 2)]
    gts = [make_sample([CAR, PED], [0, 1]).gt_instances_3d, make_sample([PED], [2]).gt_instances_3d]
    losses = head.loss_by_feat(preds, gts)
    targets = head.get_targets(gts, torch.device("cpu"))
    for t, (pred, tgt) in enumerate(zip(preds, targets)):
        heat = pred["heatmap"].sigmoid().clamp(1e-4, 1 - 1e-4)
        n_peaks = max(int(tgt.heatmap.eq(1).sum()), 1)
        ref_heat = _focal_sum(heat, tgt.heatmap.double()) / n_peaks
        assert losses[f"task{t}.loss_heatmap"].item() == pytest.approx(ref_heat.item(), rel=1e-5)
        l1, kls = 0.0, []
        for fi in range(2):
            for k in torch.nonzero(tgt.mask[fi]).view(-1).tolist():
                cell = int(tgt.ind[fi, k])
                y, x = divmod(cell, 32)
                code = torch.cat([pred[n][fi, :, y, x] for n in ("reg", "height", "dim", "rot")])
                target = tgt.anno_box[fi, k].double()
                l1 += (code - target).abs().sum().item()
                # Decode both at the cell, in metres: the module default (the paper's metric BGL).
                def box(c):
                    return torch.stack([(x + c[0]) * 0.32, (y + c[1]) * 0.32 - 5.12, c[2], c[3].exp(), c[4].exp(),
                                        c[5].exp(), torch.atan2(c[6], c[7])])
                kls.append(_gaussian_kl(box(code), box(target), a=[3.0, 1.0, 1.0][int(tgt.labels[fi, k])]))
        n_pos = int(tgt.mask.sum())
        assert n_pos == (1 if t == 0 else 2)
        assert losses[f"task{t}.loss_bbox"].item() == pytest.approx(0.25 * l1 / (n_pos + 1e-4), rel=1e-5)
        assert losses[f"task{t}.loss_gaussian"].item() == pytest.approx(torch.stack(kls).mean().item(), rel=1e-5)


def test_bgl_cell_unit_option_scales_xy_offsets():
    """With the authors' cell units, an x-only offset error costs (1 / 0.32)^2 more in the centre term."""
    gts = [make_sample([CAR], [0]).gt_instances_3d]
    values = {}
    for cells in (False, True):
        head = build(bgl_xy_in_cells=cells).pts_bbox_head
        tgt = head.get_targets(gts, torch.device("cpu"))[0]
        cell = int(tgt.ind[0, 0])
        y, x = divmod(cell, 32)
        pred = {k: torch.zeros(1, c, 32, 32, dtype=torch.float64)
                for k, c in dict(reg=2, height=1, dim=3, rot=2, heatmap=1).items()}
        code = tgt.anno_box[0, 0].double()
        for name, sl in (("reg", slice(0, 2)), ("height", slice(2, 3)), ("dim", slice(3, 6)), ("rot", slice(6, 8))):
            pred[name][0, :, y, x] = code[sl]
        pred["reg"][0, 0, y, x] += 0.5  # half a cell off in x
        values[cells] = head.loss_by_feat([pred, {k: v.clone() for k, v in pred.items()} | dict(
            heatmap=torch.zeros(1, 2, 32, 32, dtype=torch.float64))], gts)["task0.loss_gaussian"].item()
    assert values[False] > 0
    assert values[True] == pytest.approx(values[False] / 0.32 ** 2, rel=1e-6)


def test_empty_frames_train_and_predict_nothing():
    model = build()
    gen = torch.Generator().manual_seed(3)
    empty = torch.zeros(0, 4)
    data = model.data_preprocessor(batch([empty, random_points(20, gen)],
                                         [make_sample([], []), make_sample([CAR], [0])]), True)
    losses = model(**data, mode="loss")
    assert all(torch.isfinite(v) for v in losses.values())
    all_empty = model.data_preprocessor(batch([empty, empty], [make_sample([], []), make_sample([], [])]), True)
    losses = model(**all_empty, mode="loss")
    assert all(torch.isfinite(v) for v in losses.values())
    assert losses["task0.loss_bbox"].item() == 0.0 and losses["task0.loss_gaussian"].item() == 0.0
    model.eval()
    with torch.no_grad():
        preds = model(**all_empty, mode="predict")
    assert [p.pred_instances_3d.bboxes_3d.shape[0] for p in preds] == [0, 0]


def test_degenerate_gt_skipped_with_warning_and_nonfinite_predictions_stay_finite(monkeypatch):
    head = build().pts_bbox_head
    gts = [make_sample([CAR, [5.0, 0.0, -1.0, 0.0, 1.0, 1.0, 0.0], [5.0, 1.0, -1.0, 1.0, 1.0, -1.0, 0.0]],
                       [0, 0, 0]).gt_instances_3d]
    preds = [{k: torch.randn(1, c, 32, 32) for k, c in dict(reg=2, height=1, dim=3, rot=2, heatmap=n).items()}
             for n in (1, 2)]
    preds[0]["dim"][:] = float("inf")
    preds[0]["reg"][0, 0, ::2] = float("nan")
    preds[0]["rot"][:] = 0.0
    preds[0]["heatmap"][0, 0, 0] = float("-inf")
    logged = []
    monkeypatch.setattr(center_head, "print_log", lambda msg, **kw: logged.append((msg, kw.get("level"))))
    losses = head.loss_by_feat(preds, gts)
    assert len(logged) == 1 and "skipped 2 ground-truth box" in logged[0][0] and logged[0][1] == logging.WARNING
    assert all(torch.isfinite(v) for v in losses.values()), losses
    assert int(head.get_targets(gts, torch.device("cpu"))[0].mask.sum()) == 1


def test_bad_inputs_name_the_argument():
    model = build()
    with pytest.raises(ValueError, match=r"inputs\['points'\]\[1\] must be a float Tensor \[N, C\]"):
        model.data_preprocessor(batch([torch.zeros(3, 4), torch.zeros(3)], [make_sample([], [])] * 2))
    with pytest.raises(TypeError, match=r"inputs\['points'\] must be a list"):
        model.data_preprocessor(batch(torch.zeros(3, 4), [make_sample([], [])]))
    with pytest.raises(ValueError, match="data_samples must hold one Det3DDataSample per frame"):
        model(**batch([torch.zeros(3, 4)], []), mode="loss")
    bad = make_sample([], [])
    bad.gt_instances_3d.bboxes_3d = torch.zeros(1, 8)
    bad.gt_instances_3d.labels_3d = torch.zeros(1, dtype=torch.long)
    with pytest.raises(ValueError, match=r"batch_gt_instances_3d\[0\].bboxes_3d must be a Tensor \(or a box object\) "
                                         r"\[M, 7\] or \[M, 9\], got torch.Size\(\[1, 8\]\)"):
        model(**batch([torch.rand(3, 4)], [bad]), mode="loss")
    with pytest.raises(ValueError, match="pts_bev_proj must be dict"):
        MODELS.build(dict(tiny_model_cfg(), pts_bev_proj=dict(in_channels=3)))
