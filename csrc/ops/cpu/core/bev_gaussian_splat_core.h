// The CPU BEV Gaussian splat on raw, contiguous arrays: torch-free, shared by the torch op
// (../bev_gaussian_splat_kernel.cpp) and the OpenVINO op (csrc/openvino/bev_gaussian_splat_op.cpp). The maths
// are ops/bev_gaussian_splat_math.h (shared with CUDA); the contract is docs/ops.md.
#pragma once

#include <cstdint>

#include "ops/cpu/core/parallel.h"

namespace rgd3d_plugin {
namespace core {

// N Gaussians with C channels, row-major and contiguous: means2d [N, 2], cov2d [N, 3] (a, b, c of the pixel-unit
// covariance [[a, b], [b, c]]), opacities [N], features [N, C], means3d [N, 3] (compositing order only),
// batch_idx [N] (frame of each Gaussian).
template <typename T>
struct SplatInputs {
  const T* means2d;
  const T* cov2d;
  const T* opacities;
  const T* features;
  const T* means3d;
  const int64_t* batch_idx;
  int64_t n;
  int64_t channels;
};

// The map: B frames of H x W pixels, and the compositing thresholds.
struct SplatGrid {
  int64_t batch_size;
  int64_t height;
  int64_t width;
  double alpha_min;
  double alpha_max;
  double t_min;
};

// Throws ValueError unless batch_size >= 1, height >= 1 and width >= 1 (the messages of the torch op).
void check_splat_grid(int64_t batch_size, int64_t height, int64_t width);

// Forward: out [B, C, H, W], final_t [B, H, W] (the transmittance after the last Gaussian) and n_contrib
// [B, H, W] (how far down its tile's sorted list each pixel's last added Gaussian sits), every element written.
// Throws ValueError for a bad grid or a batch_idx outside [0, B) (naming the first). T: float or double.
template <typename T>
void splat_forward(const SplatInputs<T>& in, const SplatGrid& grid, T* out, T* final_t, int32_t* n_contrib,
                   const ParallelFor& parallel_for);

// Backward: grad_means2d [N, 2], grad_cov2d [N, 3], grad_opacities [N], grad_features [N, C] from
// grad_out [B, C, H, W] and the forward's final_t and n_contrib. Deterministic (no atomics).
template <typename T>
void splat_backward(const SplatInputs<T>& in, const SplatGrid& grid, const T* grad_out, const T* final_t,
                    const int32_t* n_contrib, T* grad_means2d, T* grad_cov2d, T* grad_opacities, T* grad_features,
                    const ParallelFor& parallel_for);

}  // namespace core
}  // namespace rgd3d_plugin
