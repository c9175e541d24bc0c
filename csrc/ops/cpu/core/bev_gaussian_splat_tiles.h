// What the CPU splat core's two halves share: the tile binning that bev_gaussian_splat_core.cpp builds, and the
// per-tile forward and backward of ../capability/bev_gaussian_splat_tiles.cpp, which setup.py (and the OpenVINO
// build, csrc/openvino/CMakeLists.txt) compiles once per CPU capability (baseline, and -mavx2 -mfma on x86-64)
// into namespaces cpu_default and cpu_avx2. Torch-free, internal to the core.
#pragma once

#include <cstdint>
#include <vector>

#include "ops/bev_gaussian_splat_math.h"
#include "ops/cpu/core/parallel.h"

namespace rgd3d_plugin {

// Which Gaussians each (batch item, tile) composites, in compositing order (ref §12: z descending, then x, then
// y ascending; one position: input order).
template <typename T>
struct Binning {
  int64_t tiles_x = 0;
  int64_t tiles_per_item = 0;
  std::vector<splat::Splat2D<T>> splats;  // [N]
  std::vector<int64_t> tile_begin;  // [B * tiles_per_item + 1] into the instance arrays
  std::vector<int32_t> inst_gauss;  // [I] the Gaussian of each (tile, Gaussian) instance, tile-major
  std::vector<int64_t> inst_slot;   // [I] the instance's slot in Gaussian-major order (backward partials)
  std::vector<int64_t> gauss_begin; // [N + 1] first slot of each Gaussian
  std::vector<double> reach;        // [N] 2 (ln(opacity / alpha_min) + margin), or +inf: see row_reach
};

// out [B, C, H, W], final_t and n_contrib [B, H, W] from the binning and features [N, C].
template <typename T>
using ForwardTiles = void (*)(const Binning<T>& bin, const T* features, int64_t channels, int64_t batch_size,
                              int64_t height, int64_t width, T alpha_min, T alpha_max, T t_min, T* out, T* final_t,
                              int32_t* n_contrib, const core::ParallelFor& parallel_for);

// grad_means2d [N, 2], grad_cov2d [N, 3], grad_opacities [N], grad_features [N, C] from grad_out [B, C, H, W].
template <typename T>
using BackwardTiles = void (*)(const Binning<T>& bin, const T* grad_out, const T* cov2d, const T* features,
                               const T* final_t, const int32_t* n_contrib, int64_t n, int64_t channels,
                               int64_t batch_size, int64_t height, int64_t width, T alpha_min, T alpha_max,
                               T* grad_means2d, T* grad_cov2d, T* grad_opacities, T* grad_features,
                               const core::ParallelFor& parallel_for);

template <typename T>
struct TileKernels {
  ForwardTiles<T> forward;
  BackwardTiles<T> backward;
};

// Defined by capability/bev_gaussian_splat_tiles.cpp, once per compiled capability (float and double).
namespace cpu_default {
template <typename T>
TileKernels<T> tile_kernels();
}  // namespace cpu_default
namespace cpu_avx2 {
template <typename T>
TileKernels<T> tile_kernels();
}  // namespace cpu_avx2

}  // namespace rgd3d_plugin
