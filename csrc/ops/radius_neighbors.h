// Host-side set-up of `radius_neighbors`, shared by the CPU kernel and the CUDA binding (ATen, host only): input
// checks, the cell grid (one small device-to-host copy), the cell key of every point and the (key, index) sort.
// Defined in radius_neighbors.cpp.
#pragma once

#include <ATen/ATen.h>

#include "ops/radius_neighbors_math.h"

namespace rgd3d_plugin {
namespace radius {

// Cells are a hair larger than the radius so that rounding in floor((x - min) / cell) can never put two
// points closer than the radius more than one cell apart.
constexpr double kCellSlack = 1.0 + 1e-7;

struct Prepared {
  at::Tensor xyz;          // [N, 3] contiguous, input dtype
  at::Tensor keys;         // [N] int64 cell key of each point
  at::Tensor sorted_keys;  // [N] keys ascending
  at::Tensor order;        // [N] point index at each sorted position (ties by index)
  Grid grid;
  int64_t n;
};

// Checks the inputs (TORCH_CHECK_VALUE / TORCH_CHECK_TYPE, naming the argument), then builds the grid and the
// sorted cell keys on the inputs' device.
Prepared prepare(const at::Tensor& xyz, const at::Tensor& batch_idx, double radius);

}  // namespace radius
}  // namespace rgd3d_plugin
