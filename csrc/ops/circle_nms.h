// Host-side checks of `circle_nms`, shared by the CPU kernel and the CUDA binding (ATen, host only). Defined in
// circle_nms.cpp.
#pragma once

#include <ATen/core/Tensor.h>

#include "ops/circle_nms_math.h"

namespace rgd3d_plugin {
namespace nms {

// Checks centers [B, K, 2] float32/float64, valid [B, K] bool on the same device, post_max_size >= 0
// (TORCH_CHECK_VALUE / TORCH_CHECK_TYPE, naming the argument).
void check_inputs(const at::Tensor& centers, const at::Tensor& valid, int64_t post_max_size);

}  // namespace nms
}  // namespace rgd3d_plugin
