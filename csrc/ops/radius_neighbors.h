// Host-side set-up of `radius_neighbors` (ATen, host only): the input checks both backends share, and the CUDA
// binding's set-up on the device: the cell grid (one small device-to-host copy, then the torch-free core's
// make_grid), the cell key of every point and the (key, index) sort. The CPU backend does the same set-up in the
// torch-free core (cpu/core/radius_neighbors_core.h). Defined in radius_neighbors.cpp.
#pragma once

#include <ATen/core/Tensor.h>

#include "ops/radius_neighbors_math.h"

namespace rgd3d_plugin {
namespace radius {

// Checks xyz [N, 3] float32/float64 and batch_idx [N] int64 on the same device (TORCH_CHECK_VALUE /
// TORCH_CHECK_TYPE, naming the argument).
void check_inputs(const at::Tensor& xyz, const at::Tensor& batch_idx);

struct Prepared {
  at::Tensor xyz;          // [N, 3] contiguous, input dtype
  at::Tensor keys;         // [N] int64 cell key of each point
  at::Tensor sorted_keys;  // [N] keys ascending
  at::Tensor order;        // [N] point index at each sorted position (ties by index)
  Grid grid;
  int64_t n;
};

// Checks the inputs and the radius (ValueError / TypeError, naming the argument), then builds the grid and the
// sorted cell keys on the inputs' device.
Prepared prepare(const at::Tensor& xyz, const at::Tensor& batch_idx, double radius);

}  // namespace radius
}  // namespace rgd3d_plugin
