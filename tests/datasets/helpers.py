"""Small helpers shared by the dataset and synthetic-data tests."""
import torch
from mmengine.structures import InstanceData


def ground_truth_as_predictions(dataset):
    """Each val sample with its own radar-frame ground truth (known classes) as predictions, score 1."""
    samples = []
    for i in range(len(dataset)):
        sample, ann = dataset[i]["data_samples"], dataset.get_data_info(i)["ann_info"]
        keep = ann["gt_labels_3d"] >= 0
        sample.pred_instances_3d = InstanceData(bboxes_3d=torch.from_numpy(ann["gt_bboxes_3d"][keep]),
                                                scores_3d=torch.ones(int(keep.sum())),
                                                labels_3d=torch.from_numpy(ann["gt_labels_3d"][keep]))
        samples.append(sample)
    return samples
