"""Scopes inside this plugin's components with mmdet 3.3 installed: a name that this plugin registers too is built
as ours, with a note naming mmdet's class and ours; another name of mmdet's is mmdet's; a name that no scope tried
provides is an error naming the key and the scopes; RGD3D_NO_SCOPE_SUBSTITUTION=1 builds mmdet's class.
tests/integration/test_scopes.py checks the same where mmdet is absent.
"""
import pytest
from mmengine.registry import DefaultScope

from rgd3d_plugin.integration import scopes
from rgd3d_plugin.models.losses.focal_loss import GaussianFocalLoss
from rgd3d_plugin.models.losses.l1_loss import L1Loss
from rgd3d_plugin.registry import MODELS, build_nested

HEAD = dict(type="rgd3d_plugin.CenterHead", in_channels=8, tasks=[dict(num_class=1, class_names=["Car"])],
            bbox_coder=dict(type="CenterPointBBoxCoder", pc_range=[0, 0], out_size_factor=2, voxel_size=[0.16, 0.16],
                            code_size=7),
            loss_cls=dict(type="mmdet.GaussianFocalLoss", reduction="mean"),
            loss_bbox=dict(type="mmdet.L1Loss", reduction="mean", loss_weight=0.25))


@pytest.fixture
def mmdet_losses(mmdet3d):
    from mmdet.models import losses

    return losses


def _qualified(cls) -> str:
    return f"{cls.__module__}.{cls.__qualname__}"


def test_inside_mmdet3ds_scope_our_head_builds_our_losses_and_says_so(mmdet_losses, notes):
    from mmdet3d.registry import MODELS as MMDET3D_MODELS

    with DefaultScope.overwrite_default_scope("mmdet3d"):
        head = MMDET3D_MODELS.build(HEAD)
    assert type(head.loss_cls) is GaussianFocalLoss and type(head.loss_bbox) is L1Loss
    assert head.loss_bbox.loss_weight == 0.25
    assert notes == [
        f"rgd3d_plugin: loss_cls names `mmdet.GaussianFocalLoss` ({_qualified(mmdet_losses.GaussianFocalLoss)}); "
        f"this plugin's part builds its own `{_qualified(GaussianFocalLoss)}` there, which it calls with its own "
        "signatures (docs/drop_in.md, \"Scopes inside our components\"; RGD3D_NO_SCOPE_SUBSTITUTION=1 builds the "
        "named class instead)",
        f"rgd3d_plugin: loss_bbox names `mmdet.L1Loss` ({_qualified(mmdet_losses.L1Loss)}); this plugin's part builds "
        f"its own `{_qualified(L1Loss)}` there, which it calls with its own signatures (docs/drop_in.md, \"Scopes "
        "inside our components\"; RGD3D_NO_SCOPE_SUBSTITUTION=1 builds the named class instead)"]
    with DefaultScope.overwrite_default_scope("mmdet3d"):
        MMDET3D_MODELS.build(HEAD)
    assert len(notes) == 2  # once per pair


def test_a_name_only_mmdet_registers_is_mmdets(mmdet_losses, notes):
    loss = build_nested(MODELS, dict(type="mmdet.SmoothL1Loss", beta=0.5), key="loss_bbox")
    assert type(loss) is mmdet_losses.SmoothL1Loss and loss.beta == 0.5
    assert notes == []


def test_a_name_no_scope_provides_is_an_error_naming_the_key_and_the_scopes(mmdet_losses, notes):
    with pytest.raises(ValueError) as err:
        build_nested(MODELS, dict(type="mmdet.NoSuchLoss"), key="loss_bbox")
    assert str(err.value) == ("loss_bbox: no scope tried provides the type 'mmdet.NoSuchLoss' in the model registry "
                              "(scopes tried: rgd3d_plugin, mmdet)")


def test_switched_off_the_named_class_is_built(mmdet_losses, notes, monkeypatch):
    monkeypatch.setenv(scopes.SWITCH, "1")
    loss = build_nested(MODELS, dict(type="mmdet.GaussianFocalLoss"), key="loss_cls")
    assert type(loss) is mmdet_losses.GaussianFocalLoss
    assert notes == []
