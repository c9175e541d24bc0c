"""Scopes inside this plugin's components, where mmdet is not installed (this project's environment): a name that
this plugin registers too is built as ours with one note per pair, another scope is honoured as written, a name
that no scope tried provides is an error naming the key and the scopes; RGD3D_NO_SCOPE_SUBSTITUTION=1 honours
every scope. tests/interop/test_scope_substitution.py checks the same with mmdet installed.
"""
import importlib.util

import pytest
from mmengine.model import BaseDataPreprocessor

from rgd3d_plugin.integration import scopes
from rgd3d_plugin.models.heads import CenterHead
from rgd3d_plugin.models.losses.focal_loss import GaussianFocalLoss
from rgd3d_plugin.models.losses.l1_loss import L1Loss
from rgd3d_plugin.registry import MODELS, build_nested

pytestmark = pytest.mark.skipif(importlib.util.find_spec("mmdet") is not None,
                                reason="the cases without mmdet; with mmdet: tests/interop/test_scope_substitution.py")

OURS = "rgd3d_plugin.models.losses.focal_loss.GaussianFocalLoss"
HEAD = dict(in_channels=8, tasks=[dict(num_class=1, class_names=["Car"])],
            bbox_coder=dict(type="CenterPointBBoxCoder", pc_range=[0, 0], out_size_factor=2, voxel_size=[0.16, 0.16],
                            code_size=7))


def test_a_name_we_register_is_built_as_ours_with_one_note_per_pair(notes):
    loss = build_nested(MODELS, dict(type="mmdet.GaussianFocalLoss", alpha=3.0), key="loss_cls")
    assert type(loss) is GaussianFocalLoss and loss.alpha == 3.0
    assert len(notes) == 1
    assert notes[0].startswith(f"rgd3d_plugin: loss_cls names `mmdet.GaussianFocalLoss`; this plugin's part builds "
                               f"its own `{OURS}` there")
    assert "RGD3D_NO_SCOPE_SUBSTITUTION=1 builds the named class instead" in notes[0]
    build_nested(MODELS, dict(type="mmdet.GaussianFocalLoss"), key="loss_cls")  # the same pair: no second note
    build_nested(MODELS, dict(type="mmdet3d.GaussianFocalLoss"), key="loss_cls")  # another requested name: one more
    assert len(notes) == 2 and "`mmdet3d.GaussianFocalLoss`" in notes[1]
    assert type(build_nested(MODELS, dict(type="rgd3d_plugin.L1Loss"), key="loss_bbox")) is L1Loss  # ours: no note
    assert type(build_nested(MODELS, dict(type="L1Loss"), key="loss_bbox")) is L1Loss
    assert len(notes) == 2


def test_a_component_names_the_key_of_its_part(notes):
    head = CenterHead(**HEAD, loss_cls=dict(type="mmdet.GaussianFocalLoss"))
    assert type(head.loss_cls) is GaussianFocalLoss
    assert len(notes) == 1 and notes[0].startswith("rgd3d_plugin: loss_cls names `mmdet.GaussianFocalLoss`")
    with pytest.raises(ValueError, match=r"loss_bbox: no scope tried provides the type 'mmdet.NoSuchLoss' in the "
                                         r"model registry \(scopes tried: rgd3d_plugin, mmdet \(mmdet is not "
                                         r"installed\)\)"):
        MODELS.build(dict(type="CenterHead", **HEAD, loss_bbox=dict(type="mmdet.NoSuchLoss")))


def test_another_scope_is_honoured_as_written(notes):
    built = build_nested(MODELS, dict(type="mmengine.BaseDataPreprocessor"), key="data_preprocessor")
    assert type(built) is BaseDataPreprocessor  # mmengine's own: this plugin registers no such name
    assert notes == []


@pytest.mark.parametrize("cfg_type, scopes_tried", [
    ("NoSuchLoss", "rgd3d_plugin, mmengine"),  # no scope: ours, then mmengine's root
    ("rgd3d_plugin.NoSuchLoss", "rgd3d_plugin"),
    ("mmdet.NoSuchLoss", "rgd3d_plugin, mmdet (mmdet is not installed)"),
    ("mmdet.SmoothL1Loss", "rgd3d_plugin, mmdet (mmdet is not installed)"),  # mmdet's, which is absent here
    ("somewhere.L1Loss", "somewhere (somewhere is not installed)"),  # not a scope we re-implement: as written
])
def test_a_name_no_scope_provides_is_an_error_naming_the_key_and_the_scopes(notes, cfg_type, scopes_tried):
    with pytest.raises(ValueError) as err:
        build_nested(MODELS, dict(type=cfg_type), key="loss_bbox")
    assert str(err.value) == (f"loss_bbox: no scope tried provides the type '{cfg_type}' in the model registry "
                              f"(scopes tried: {scopes_tried})")
    assert notes == []


def test_switched_off_every_scope_is_honoured_as_written(notes, monkeypatch):
    monkeypatch.setenv(scopes.SWITCH, "1")
    with pytest.raises(ValueError, match=r"^loss_cls: no scope tried provides the type 'mmdet.GaussianFocalLoss' in "
                                         r"the model registry \(scopes tried: mmdet \(mmdet is not installed\)\)$"):
        build_nested(MODELS, dict(type="mmdet.GaussianFocalLoss"), key="loss_cls")
    assert type(build_nested(MODELS, dict(type="GaussianFocalLoss"), key="loss_cls")) is GaussianFocalLoss
    assert notes == []
