"""Every registered dataset, transform, hook, vis backend and the runner refuse an unknown argument by name.

Built from config dicts through the registries, as a config would build them; a component registered
later without an entry here fails the coverage test.
"""
import pytest
import torch
from mmengine.registry import DefaultScope

import rgd3d_plugin.datasets  # noqa: F401  (registers the datasets and transforms)
import rgd3d_plugin.engine  # noqa: F401  (registers the hooks and the runner)
import rgd3d_plugin.visualization.vis_backend  # noqa: F401  (registers the vis backend)
from rgd3d_plugin.registry import DATASETS, HOOKS, RUNNERS, TRANSFORMS, VISBACKENDS

RANGE = [0, -25.6, -3, 51.2, 25.6, 2]
# The least each one needs; the test adds an argument none of them takes.
REQUIRED = {
    (TRANSFORMS, "GlobalRotScaleTrans"): {}, (TRANSFORMS, "LoadAnnotations3D"): {},
    (TRANSFORMS, "LoadPointsFromFile"): {}, (TRANSFORMS, "LoadPointsFromDict"): {},
    (TRANSFORMS, "CameraFOVFilter"): {}, (TRANSFORMS, "ObjectNameFilter"): dict(classes=["Car"]),
    (TRANSFORMS, "ObjectRangeFilter"): dict(point_cloud_range=RANGE), (TRANSFORMS, "Pack3DDetInputs"): {},
    (TRANSFORMS, "PointShuffle"): {}, (TRANSFORMS, "PointsRangeFilter"): dict(point_cloud_range=RANGE),
    (TRANSFORMS, "RandomFlip3D"): {}, (TRANSFORMS, "RemoveDuplicatePoints"): {},
    (DATASETS, "VoDDataset"): dict(ann_file="infos.pkl"), (DATASETS, "TJ4DDataset"): dict(ann_file="infos.pkl"),
    (HOOKS, "AdaptiveThreadsHook"): {}, (HOOKS, "EpochSeedHook"): {},
    (HOOKS, "PredictionPictureHook"): dict(show_dir="unused"), (HOOKS, "TrainTimeBudgetHook"): dict(max_seconds=1),
    (VISBACKENDS, "OptionalTensorboardVisBackend"): dict(save_dir="unused"),
}


def _ours(registry):
    return {name for name, cls in registry.module_dict.items() if cls.__module__.startswith("rgd3d_plugin.")}


def test_every_registered_component_is_covered():
    for registry in (TRANSFORMS, DATASETS, HOOKS, VISBACKENDS):
        assert _ours(registry) == {name for reg, name in REQUIRED if reg is registry}, registry.name
    assert _ours(RUNNERS) == {"RGD3DRunner"}


@pytest.mark.parametrize("registry, name", list(REQUIRED), ids=[name for _, name in REQUIRED])
def test_unknown_argument_is_refused_by_name(registry, name, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # nothing may be written before the error, but if it were, not in the repo
    with DefaultScope.overwrite_default_scope("rgd3d_plugin"), \
            pytest.raises(TypeError, match="unexpected keyword argument 'no_such_option'"):
        registry.build(dict(type=name, no_such_option=1, **REQUIRED[(registry, name)]))
    assert not any(tmp_path.iterdir())


def test_runner_constructor_refuses_an_unknown_argument(tmp_path):
    # Built from a config, a Runner reads the keys it knows: the rest of a config is its variables
    # (point_cloud_range, lr, ...), which mmengine's Runner.from_cfg leaves alone by design.
    with pytest.raises(TypeError, match="unexpected keyword argument 'no_such_option'"):
        RUNNERS.get("RGD3DRunner")(model=torch.nn.Linear(1, 1), work_dir=str(tmp_path), no_such_option=1)


@pytest.mark.parametrize("argument", [dict(data_prefix=dict(pts="velodyne")),
                                      dict(filter_cfg=dict(filter_empty_gt=True)),
                                      dict(modality=dict(use_lidar=True)), dict(box_type_3d="LiDAR")])
def test_datasets_refuse_the_mmdet3d_arguments_they_would_ignore(argument):
    # mmdet3d's KittiDataset takes these; here the info files hold paths relative to data_root and
    # filter_empty_gt is the filter, so each one would be silently ignored: it is refused instead.
    name = next(iter(argument))
    with DefaultScope.overwrite_default_scope("rgd3d_plugin"), \
            pytest.raises(TypeError, match=rf"unexpected keyword argument '{name}'"):
        DATASETS.build(dict(type="VoDDataset", ann_file="infos.pkl", **argument))
