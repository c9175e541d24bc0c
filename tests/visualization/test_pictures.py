"""The pictures: boxes are drawn where they belong (found by pixel colour), orientation, bad input."""
import matplotlib.image as mpimg
import numpy as np
import pytest
import torch
from matplotlib.colors import to_rgb

from rgd3d_plugin.visualization import GT_COLOR, PRED_COLOR, save_bev, save_camera_boxes, save_feature_maps
from rgd3d_plugin.visualization.bev import bev_box_outlines
from rgd3d_plugin.visualization.camera import projected_box_edges
from rgd3d_plugin.visualization.feature_maps import activation_map

RANGE = [0.0, -25.6, -3.0, 51.2, 25.6, 2.0]


def colour_mask(png, colour, tol=0.08):
    rgb = mpimg.imread(png)[..., :3]
    return np.all(np.abs(rgb - np.array(to_rgb(colour))) < tol, axis=-1)


def centroid(mask):
    rows, cols = np.nonzero(mask)
    return rows.mean() / mask.shape[0], cols.mean() / mask.shape[1]


def test_bev_outline_geometry():
    # A 4 x 2 box at (10, 5) turned by 90 degrees: corners at x = 10 -/+ 1, y = 5 -/+ 2; front at +y.
    path = bev_box_outlines(np.array([[10.0, 5.0, 0.0, 4.0, 2.0, 1.5, np.pi / 2]]))[0]  # (y, x)
    np.testing.assert_allclose(path[:4], [[3, 11], [7, 11], [7, 9], [3, 9]], atol=1e-12)
    np.testing.assert_allclose(path[4], path[0])
    np.testing.assert_allclose(path[5], [7, 10], atol=1e-12)  # front-edge midpoint
    np.testing.assert_allclose(path[6], [5, 10])


def test_bev_draws_gt_and_predictions_where_they_are(tmp_path):
    gt = np.array([[40.0, 15.0, -1.0, 4.0, 2.0, 1.5, 0.0]])  # far ahead, on the left
    pred = np.array([[8.0, -15.0, -1.0, 4.0, 2.0, 1.5, 0.3], [30.0, 0.0, -1.0, 4.0, 2.0, 1.5, 0.0]])
    points = np.random.default_rng(0).uniform([0, -25, -2], [50, 25, 2], (300, 3))
    png = save_bev(str(tmp_path / "bev.png"), points, gt, torch.tensor(pred), torch.tensor([0.9, 0.05]), RANGE,
                   score_thr=0.1)
    green, red = colour_mask(png, GT_COLOR), colour_mask(png, PRED_COLOR)
    # Each box's outline is ~20 px long per side at 100 dpi; the legend adds a few pixels of each colour.
    assert green.sum() > 40 and red.sum() > 40
    legend_free = slice(int(0.2 * green.shape[0]), None)  # the legend sits at the top right
    gy, gx = centroid(green[legend_free])
    ry, rx = centroid(red[legend_free])
    assert gx < 0.5 and ry > gy and rx > 0.5  # x forward is up, y left is left
    # The score-filtered prediction at (30, 0) is not drawn: no red around the image centre column.
    col = red[:, int(0.45 * red.shape[1]):int(0.58 * red.shape[1])]
    assert col[int(0.3 * red.shape[0]):int(0.6 * red.shape[0])].sum() == 0


def test_bev_without_boxes_has_no_box_colours_outside_the_legend(tmp_path):
    png = save_bev(str(tmp_path / "empty.png"), np.zeros((0, 4)), None, None, None, RANGE)
    green = colour_mask(png, GT_COLOR)
    assert green[int(0.2 * green.shape[0]):].sum() == 0


def test_bad_input_names_the_argument(tmp_path):
    with pytest.raises(ValueError, match=r"gt_boxes must have shape \[N, 7\]"):
        save_bev(str(tmp_path / "x.png"), None, np.zeros((2, 6)))
    with pytest.raises(ValueError, match="pred_scores has 1 entries for 2 pred_boxes"):
        save_bev(str(tmp_path / "x.png"), None, None, np.zeros((2, 7)), [0.5])
    with pytest.raises(ValueError, match="path must end with .png"):
        save_bev(str(tmp_path / "x.jpg"))
    with pytest.raises(ValueError, match=r"features must have shape \[C, H, W\]"):
        activation_map(torch.zeros(4, 4))
    with pytest.raises(ValueError, match="image must have shape"):
        save_camera_boxes(str(tmp_path / "c.png"), np.zeros((4, 4)), {}, None)


def test_feature_maps_norm_and_orientation(tmp_path):
    feats = torch.zeros(3, 32, 32)  # [C, H (y), W (x)]
    feats[:, 28, 30] = torch.tensor([3.0, 4.0, 0.0])  # y index 28 (left), x index 30 (far)
    act = activation_map(feats[None])
    assert act.shape == (32, 32) and act[28, 30] == 5.0 and act.sum() == 5.0
    png = save_feature_maps(str(tmp_path / "fm.png"), {"a": feats, "b": feats * 0.5}, RANGE)
    mirrored = save_feature_maps(str(tmp_path / "fm2.png"), {"a": feats.flip(1), "b": feats}, RANGE)

    def bright_far_left(path):  # magma's top colour in the top-left region of the first panel
        bright = colour_mask(path, "#fcfdbf", tol=0.1)
        return bright[: int(0.3 * bright.shape[0]), : int(0.35 * bright.shape[1] / 2)].sum()

    assert bright_far_left(png) > 0  # far ahead = up, left (+y) = left
    assert bright_far_left(mirrored) == 0  # y index 3 is on the right


def test_camera_projection_against_pinhole(tmp_path):
    # Identity extrinsics with the axes swapped radar (x fwd, y left, z up) -> camera (x right, y down, z fwd).
    tr = np.array([[0, -1, 0, 0], [0, 0, -1, 0], [1, 0, 0, 0], [0, 0, 0, 1]], dtype=np.float64)
    p2 = np.eye(4)
    p2[:3, :3] = [[100, 0, 50], [0, 100, 40], [0, 0, 1]]
    calib = dict(P2=p2, R0_rect=np.eye(4), Tr_velo_to_cam=tr)
    box = np.array([[10.0, 0.0, -1.0, 2.0, 2.0, 2.0, 0.0]])
    edges = projected_box_edges(box, calib)
    assert edges.shape == (12, 2, 2)
    # Corner 0 = local (-1, -1, 0) -> radar (9, -1, -1) -> camera (1, 1, 9) -> pixel (50 + 100/9, 40 + 100/9).
    np.testing.assert_allclose(edges[0, 0], [50 + 100 / 9, 40 + 100 / 9])
    behind = np.array([[-10.0, 0.0, -1.0, 2.0, 2.0, 2.0, 0.0]])
    assert projected_box_edges(behind, calib).shape == (0, 2, 2)
    image = np.full((80, 100, 3), 0.5)
    png = save_camera_boxes(str(tmp_path / "cam.png"), image, calib, box, None)
    green = colour_mask(png, GT_COLOR)
    assert green.sum() > 50
    assert colour_mask(png, PRED_COLOR).sum() == 0


def test_camera_boxes_on_a_real_vod_frame(vod_example, tmp_path):
    from rgd3d_plugin.datasets.kitti_io import read_calib, read_label
    from rgd3d_plugin.structures.boxes import camera_to_radar_boxes

    root = vod_example / "radar" / "training"
    calib = read_calib(str(root / "calib" / "00549.txt"))
    label = read_label(str(root / "label_2" / "00549.txt"))
    gt = camera_to_radar_boxes(label["location"], label["dimensions"], label["rotation_y"], calib)
    image = mpimg.imread(root / "image_2" / "00549.jpg")
    png = save_camera_boxes(str(tmp_path / "cam.png"), image, calib, gt)
    green = colour_mask(png, GT_COLOR)
    # Every labelled object's projected bottom centre lies inside the picture, and green was drawn there.
    assert green.sum() > 1000
    assert mpimg.imread(png).shape[:2] == image.shape[:2]
