// The CPU `circle_nms` on raw, contiguous arrays: torch-free, shared by the torch op (../circle_nms_kernel.cpp)
// and the OpenVINO op (csrc/openvino/circle_nms_op.cpp). The squared distance is ops/circle_nms_math.h's.
#pragma once

#include <cstdint>

#include "ops/cpu/core/parallel.h"

namespace rgd3d_plugin {
namespace core {

// Throws ValueError unless post_max_size >= 0 (the torch op's message).
void check_circle_nms_args(int64_t post_max_size);

// Greedy circle NMS of B rows of K score-sorted candidates: centers [B, K, 2], valid [B, K] (1 = takes part),
// keep [B, K] (written whole: 1 = kept). The threshold is rounded to T first, as the torch reference compares
// in the centres' dtype. Rows run in parallel, each one sequential scan. T: float or double.
template <typename T>
void circle_nms(const T* centers, const bool* valid, int64_t batch, int64_t k, double dist_thresh,
                int64_t post_max_size, bool* keep, const ParallelFor& parallel_for);

}  // namespace core
}  // namespace rgd3d_plugin
