"""What each mmdet3d constructor argument must do to a built component, checked from the arguments alone.

`EFFECTS[name](module, kwargs)` asserts that every argument in `kwargs` shows in `module` (structure, BatchNorm
eps / momentum, initialisation, a forward or a loss value), so a component that accepts an argument and
ignores it fails. The checks raise AssertionError only (structure first, before any forward that the wrong
module could refuse), so that a module built from other arguments is told apart by the same call.
"""
import math

import numpy as np
import torch
from torch import nn

# nn.BatchNorm's own values: what mmcv's norm builders use where a config leaves them unset.
TORCH_BN = dict(eps=1e-5, momentum=0.1)


def _check_norms(norms, norm_cfg, where):
    assert norms, f"{where}: no BatchNorm"
    want = dict(TORCH_BN, **{k: norm_cfg[k] for k in ("eps", "momentum") if k in norm_cfg})
    for bn in norms:
        assert (bn.eps, bn.momentum) == (want["eps"], want["momentum"]), (where, bn, want)


def _check_init(weights, init_cfg, fan_outs, where):
    """Kaiming-normal (mode fan_out, relu: std sqrt(2 / fan_out)) for None or a Kaiming entry, or a Constant's
    value. In units of Kaiming's std, torch's own init (what an ignored init_cfg leaves) measures 0.42
    (SECOND), 0.39 (SECONDFPN) and 0.07 (SeparateHead) at mmdet3d's defaults; [0.7, 1.4] is about 6
    standard errors (1 / sqrt(2 n)) of the estimate for the smallest set (SeparateHead's 192 weights)."""
    entries = init_cfg if isinstance(init_cfg, list) else [init_cfg]
    kinds = {e["type"] for e in entries if e is not None}
    if "Constant" in kinds and "Kaiming" not in kinds:
        val = next(e["val"] for e in entries if e["type"] == "Constant")
        assert all(torch.all(w == val) for w in weights), f"{where}: not constant {val}"
        return
    z = torch.cat([w.detach().flatten() / math.sqrt(2 / f) for w, f in zip(weights, fan_outs, strict=True)])
    assert 0.7 < float(z.std()) < 1.4, f"{where}: std {float(z.std())} of Kaiming's"


def second(module, kwargs):
    """Stages of layer_nums + 1 conv-BN-ReLU, the first strided; widths, bias, norm, init."""
    c_in = kwargs["in_channels"]
    bias = kwargs["conv_cfg"].get("bias", True)
    convs = []
    for stage, c_out, num, stride in zip(module.blocks, kwargs["out_channels"], kwargs["layer_nums"],
                                         kwargs["layer_strides"], strict=True):
        stage_convs = [m for m in stage if isinstance(m, nn.Conv2d)]
        assert len(stage_convs) == num + 1
        for k, conv in enumerate(stage_convs):
            assert (conv.in_channels, conv.out_channels) == (c_in if k == 0 else c_out, c_out)
            assert conv.stride == ((stride, stride) if k == 0 else (1, 1)) and conv.kernel_size == (3, 3)
            assert (conv.bias is not None) == bias
        _check_norms([m for m in stage if isinstance(m, nn.BatchNorm2d)], kwargs["norm_cfg"], "SECOND")
        convs += stage_convs
        c_in = c_out
    module.init_weights()
    init_cfg = kwargs["init_cfg"] or dict(type="Kaiming", layer="Conv2d")
    _check_init([c.weight for c in convs], init_cfg, [c.out_channels * 9 for c in convs], "SECOND")


def second_fpn(module, kwargs):
    """A kernel = stride deconv per level (a conv below 1, or at 1 with use_conv_for_no_stride); bias, norm, init."""
    deconvs = []
    for deblock, c_in, c_out, s in zip(module.deblocks, kwargs["in_channels"], kwargs["out_channels"],
                                       kwargs["upsample_strides"], strict=True):
        up = deblock[0]
        if s > 1 or (s == 1 and not kwargs["use_conv_for_no_stride"]):
            assert type(up) is nn.ConvTranspose2d and up.stride == up.kernel_size == (s, s)
            assert (up.bias is not None) == kwargs["upsample_cfg"].get("bias", True)
            deconvs.append(up)
        else:
            k = round(1 / s)
            assert type(up) is nn.Conv2d and up.stride == up.kernel_size == (k, k)
            assert (up.bias is not None) == kwargs["conv_cfg"].get("bias", True)
        assert (up.in_channels, up.out_channels) == (c_in, c_out)
        _check_norms([deblock[1]], kwargs["norm_cfg"], "SECONDFPN")
    module.init_weights()
    if deconvs:  # torch's fan_out of a transposed weight [in, out, k, k] is in * k * k
        _check_init([d.weight for d in deconvs], kwargs["init_cfg"],
                    [d.in_channels * d.kernel_size[0] ** 2 for d in deconvs], "SECONDFPN")


def separate_head(module, kwargs):
    """Per head (num_conv - 1) ConvModules of head_conv then a biased conv; kernel, padding, bias, norm, init
    and the heatmap's init_bias after init_weights."""
    k = kwargs["final_kernel"]
    finals = []
    for name, (out, num_conv) in kwargs["heads"].items():
        branch = getattr(module, name)
        assert len(branch) == num_conv
        c_in = kwargs["in_channels"]
        for hidden in list(branch)[:-1]:
            conv = hidden.conv
            assert (conv.in_channels, conv.out_channels, conv.kernel_size, conv.padding) == (
                c_in, kwargs["head_conv"], (k, k), (k // 2, k // 2))
            want_bias = kwargs["norm_cfg"] is None if kwargs["bias"] == "auto" else kwargs["bias"]
            assert (conv.bias is not None) == want_bias
            _check_norms([hidden.bn], kwargs["norm_cfg"], f"SeparateHead.{name}")
            c_in = kwargs["head_conv"]
        final = branch[-1]
        assert (final.in_channels, final.out_channels, final.kernel_size) == (c_in, out, (k, k))
        assert final.bias is not None
        finals.append(final)
    module.init_weights()
    init_cfg = kwargs["init_cfg"] or dict(type="Kaiming", layer="Conv2d")
    _check_init([f.weight for f in finals], init_cfg, [f.out_channels * k * k for f in finals], "SeparateHead")
    if "heatmap" in kwargs["heads"]:
        assert torch.all(module.heatmap[-1].bias == torch.tensor(kwargs["init_bias"], dtype=torch.float32))


def pillar_feature_net(module, kwargs):
    """The first PFN layer's input width is the raw features plus the decorations (3 + 3 + 1); the widths,
    norm, pooling mode, legacy decoration and the pillar-centre offset (voxel_size / 2 + range minimum)."""
    decorated = (kwargs["in_channels"] + 3 * kwargs["with_cluster_center"] + 3 * kwargs["with_voxel_center"]
                 + kwargs["with_distance"])
    widths = [decorated] + list(kwargs["feat_channels"])
    layers = list(module.pfn_layers)
    assert len(layers) == len(widths) - 1
    for i, layer in enumerate(layers):
        last = i == len(layers) - 1
        assert layer.linear.in_features == widths[i] and layer.linear.bias is None
        assert layer.linear.out_features == (widths[i + 1] if last else widths[i + 1] // 2)
        assert layer.mode == kwargs["mode"] and layer.last_layer == last
        _check_norms([layer.norm], kwargs["norm_cfg"], "PillarFeatureNet")
    assert module.legacy == kwargs["legacy"]
    assert (module.with_distance, module.with_cluster_center, module.with_voxel_center) == (
        kwargs["with_distance"], kwargs["with_cluster_center"], kwargs["with_voxel_center"])
    size = np.asarray(kwargs["voxel_size"], np.float64)
    want = size / 2 + np.asarray(kwargs["point_cloud_range"][:3], np.float64)
    np.testing.assert_allclose(module.voxel_size.numpy(), size, rtol=1e-6)
    np.testing.assert_allclose(module.center_offset.numpy(), want, rtol=1e-6, atol=1e-6)


def point_pillars_scatter(module, kwargs):
    """Two pillars land at their (y, x) cells of an [1, in_channels, H, W] canvas, the far corner included."""
    c, (h, w) = kwargs["in_channels"], kwargs["output_shape"]
    assert module.in_channels == c and module.output_shape == (h, w)
    feats = torch.arange(2 * c, dtype=torch.float32).view(2, c) + 1
    canvas = module(feats, torch.tensor([[0, 0, h - 1, w - 1], [0, 0, 1, 2]]), batch_size=1)
    assert canvas.shape == (1, c, h, w)
    assert torch.equal(canvas[0, :, h - 1, w - 1], feats[0]) and torch.equal(canvas[0, :, 1, 2], feats[1])
    assert int((canvas != 0).sum()) == 2 * c


def voxelization(module, kwargs):
    """On points spread over more voxels than the caps, plus max_num_points + 3 copies of one point first:
    as many voxels as the cap of the mode (train, test) or the occupied voxels allow, at most max_num_points
    points each, and the repeated point's voxel first at floor((p - range minimum) / voxel_size)."""
    size = np.asarray(kwargs["voxel_size"], np.float64)
    lo, hi = (np.asarray(kwargs["point_cloud_range"][s], np.float64) for s in (slice(0, 3), slice(3, 6)))
    grid = np.round((hi - lo) / size).astype(np.int64)
    caps = (kwargs["max_voxels"],) * 2 if isinstance(kwargs["max_voxels"], int) else tuple(kwargs["max_voxels"])
    gen = np.random.default_rng(0)
    n = int(1.5 * max(caps)) + 100
    xyz = lo + (gen.random((n, 3)) * 0.999 + 0.0005) * (hi - lo)
    first = lo + (np.array([2.5, 1.5, 0.5]) * size)
    points = np.concatenate([np.repeat(first[None], kwargs["max_num_points"] + 3, 0), xyz])
    points = torch.from_numpy(np.concatenate([points, gen.random((len(points), 2))], 1).astype(np.float32))
    cells = np.floor((points[:, :3].numpy().astype(np.float64) - lo) / size).astype(np.int64)
    occupied = len(np.unique(cells, axis=0))
    assert module.max_num_points == kwargs["max_num_points"] and module.grid_size == grid.tolist()
    for training, cap in zip((True, False), caps):
        voxels, coors, num_points = module.train(training)(points)
        assert voxels.shape[:2] == (min(cap, occupied), kwargs["max_num_points"]), (training, cap, occupied)
        assert int(num_points[0]) == kwargs["max_num_points"] and int(num_points.max()) <= kwargs["max_num_points"]
        assert coors[0].tolist() == [0, 1, 2]  # (z, y, x) of the repeated point
        assert bool((coors.numpy() < grid[::-1]).all())


def det3d_data_preprocessor(module, kwargs):
    """The points pass untouched (the image options leave a points-only batch alone); voxels only with
    voxel=True, from a Voxelization of voxel_layer's arguments, coors prefixed by the frame index."""
    gen = torch.Generator().manual_seed(0)
    points = [torch.rand(50, 4, generator=gen) * 4, torch.rand(30, 4, generator=gen) * 4]
    out = module(dict(inputs=dict(points=[p.clone() for p in points]), data_samples=None))
    assert all(torch.equal(a, b) for a, b in zip(out["inputs"]["points"], points, strict=True))
    assert module._non_blocking == kwargs["non_blocking"]
    assert ("voxels" in out["inputs"]) == kwargs["voxel"]
    if kwargs["voxel"]:
        layer = kwargs["voxel_layer"]
        assert module.voxel_layer.voxel_size == layer["voxel_size"]
        assert module.voxel_layer.max_num_points == layer["max_num_points"]
        frames = out["inputs"]["voxels"]["coors"][:, 0]
        assert set(frames.tolist()) == {0, 1} and bool((frames[1:] >= frames[:-1]).all())


def _loss_case():
    gen = torch.Generator().manual_seed(0)
    pred = torch.rand(2, 3, 4, 5, generator=gen, dtype=torch.float64) * 0.98 + 0.01
    target = torch.rand(2, 3, 4, 5, generator=gen, dtype=torch.float64)
    target[0, 0, 1, 1] = target[1, 2, 3, 4] = 1.0  # two peaks
    return pred, target


def _reduce(values, reduction):
    """'mean' or 'sum' of a list of floats."""
    return sum(values) / (len(values) if reduction == "mean" else 1)


def gaussian_focal_loss(module, kwargs):
    """The loss of CornerNet's definition, element by element in Python floats."""
    pred, target = _loss_case()
    a, g = kwargs["alpha"], kwargs["gamma"]
    values = [kwargs["pos_weight"] * (t == 1) * -math.log(p) * (1 - p) ** a
              + kwargs["neg_weight"] * -math.log(1 - p) * p ** a * (1 - t) ** g
              for p, t in zip(pred.flatten().tolist(), target.flatten().tolist())]
    got = float(module(pred, target))
    assert math.isclose(got, kwargs["loss_weight"] * _reduce(values, kwargs["reduction"]), rel_tol=1e-9)


def l1_loss(module, kwargs):
    pred, target = _loss_case()
    values = [abs(p - t) for p, t in zip(pred.flatten().tolist(), target.flatten().tolist())]
    got = float(module(pred, target))
    assert math.isclose(got, kwargs["loss_weight"] * _reduce(values, kwargs["reduction"]), rel_tol=1e-9)


EFFECTS = {"SECOND": second, "SECONDFPN": second_fpn, "SeparateHead": separate_head,
           "PillarFeatureNet": pillar_feature_net, "PointPillarsScatter": point_pillars_scatter,
           "Voxelization": voxelization, "Det3DDataPreprocessor": det3d_data_preprocessor,
           "GaussianFocalLoss": gaussian_focal_loss, "L1Loss": l1_loss}
