"""Interpolated precision at KITTI's 41 sample points and the three AP rules built on it."""
import numpy as np

from .matching import NUM_SAMPLE_POINTS


def interpolated_precision(tp: np.ndarray, fp: np.ndarray) -> np.ndarray:
    """Precision at each threshold, made non-increasing (max over the lower thresholds), zero-padded.

    Args:
        tp: [T] true positives at each threshold (T <= 41, highest threshold first).
        fp: [T] false positives.

    Returns:
        [41] float64. A threshold with tp + fp == 0 gives NaN, as in the devkits.
    """
    prec = np.zeros(NUM_SAMPLE_POINTS)
    with np.errstate(invalid="ignore", divide="ignore"):
        raw = tp / (tp + fp).astype(np.float64)
    prec[:len(raw)] = np.maximum.accumulate(raw[::-1])[::-1]
    return prec


def _sequential_sum(values: np.ndarray) -> float:
    # the devkits add the samples one by one; cumsum keeps that order (np.sum would pair them)
    return float(np.cumsum(values)[-1])


def ap_r11(prec: np.ndarray) -> float:
    """11-point AP (recalls 0, 0.1, ..., 1: every 4th of the 41 samples), in percent."""
    return _sequential_sum(prec[0::4]) / 11 * 100


def ap_r40(prec: np.ndarray) -> float:
    """KITTI's 40-point AP (samples 1..40, recall 0 left out), in percent."""
    return _sequential_sum(prec[1:]) / 40 * 100


def ap_sum41(prec: np.ndarray) -> float:
    """TJ4DRadSet's "AP40": the sum of all 41 samples (recall 0 included) over 40, in percent.

    Up to 102.5 for a perfect detector (ref §27).
    """
    return _sequential_sum(prec) / 40 * 100
