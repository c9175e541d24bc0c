// CPU splat core: tile binning here, then per-tile compositing in parallel over tiles
// (../capability/bev_gaussian_splat_tiles.cpp, the variant for this CPU). Deterministic: the forward composites
// each pixel in a fixed order, and the backward writes each (tile, Gaussian) instance's partial gradients into its
// own slot, reduced per Gaussian in tile order. Torch-free (bev_gaussian_splat_core.h).
#include "ops/cpu/core/bev_gaussian_splat_core.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <type_traits>
#include <vector>

#if defined(__linux__)
#include <sys/mman.h>
#endif

#include "ops/bev_gaussian_splat_math.h"
#include "ops/cpu/core/bev_gaussian_splat_tiles.h"
#include "ops/cpu/core/cpu_capability.h"
#include "ops/cpu/core/errors.h"

namespace rgd3d_plugin {
namespace core {
namespace {

using splat::kTileSize;
using splat::Splat2D;

// Outside the ellipse  d^T conic d <= reach  of a Gaussian, opacity * exp(power) < alpha_min, so those pixels of
// its support square are skipped without changing any alpha. The margin (in power units) covers the float
// rounding of power, whose terms are at most `terms` in size, and of the exp polynomial. +inf (the whole square)
// where alpha_min or the opacity rules the bound out (alpha_min = 0, opacity <= 0 or NaN with the checks off).
template <typename T>
double row_reach(const Splat2D<T>& s, double alpha_min) {
  const double opacity = s.opacity;
  if (!(alpha_min > 0) || !(opacity > 0) || !std::isfinite(opacity)) return std::numeric_limits<double>::infinity();
  const double rx = std::max(s.u - s.x0, s.x1 - s.u), ry = std::max(s.v - s.y0, s.y1 - s.v);
  const double terms = double(s.ca) * rx * rx + 2 * std::abs(double(s.cb)) * rx * ry + double(s.cc) * ry * ry;
  const double eps = std::is_same_v<T, float> ? 1e-5 : 1e-12;
  return 2 * (std::log(opacity / alpha_min) + 1e-2 + eps * terms);
}

template <typename T>
Binning<T> bin_gaussians(const SplatInputs<T>& in, const SplatGrid& grid, const ParallelFor& parallel_for) {
  const int64_t n = in.n, batch_size = grid.batch_size, height = grid.height, width = grid.width;
  const int64_t* batch_idx = in.batch_idx;
  for (int64_t i = 0; i < n; ++i) {  // every backend raises this, even when Python skips its value checks
    check(batch_idx[i] >= 0 && batch_idx[i] < batch_size, "bev_gaussian_splat: batch_idx[", i, "] = ", batch_idx[i],
          " is outside [0, ", batch_size, ")");
  }
  Binning<T> bin;
  bin.tiles_x = (width + kTileSize - 1) / kTileSize;
  bin.tiles_per_item = bin.tiles_x * ((height + kTileSize - 1) / kTileSize);
  bin.splats.resize(n);
  bin.reach.resize(n);
  std::vector<int64_t> touched(n);
  parallel_for(0, n, 2048, [&](int64_t lo, int64_t hi) {
    for (int64_t i = lo; i < hi; ++i) {
      Splat2D<T>& s = bin.splats[i];
      const bool hit = splat::prepare_splat(in.means2d[2 * i], in.means2d[2 * i + 1], in.cov2d[3 * i],
                                            in.cov2d[3 * i + 1], in.cov2d[3 * i + 2], in.opacities[i],
                                            static_cast<int>(height), static_cast<int>(width), &s);
      bin.reach[i] = hit ? row_reach(s, grid.alpha_min) : 0.0;
      touched[i] = hit ? int64_t(s.x1 / kTileSize - s.x0 / kTileSize + 1) * (s.y1 / kTileSize - s.y0 / kTileSize + 1)
                       : 0;
    }
  });
  bin.gauss_begin.assign(n + 1, 0);
  std::partial_sum(touched.begin(), touched.end(), bin.gauss_begin.begin() + 1);

  std::vector<int64_t> order;
  order.reserve(n);
  for (int64_t i = 0; i < n; ++i) {
    if (touched[i] > 0) order.push_back(i);
  }
  // Equal positions keep their input order (stable). NaN heights (possible only with the value checks off) sort
  // last instead of breaking the ordering.
  const T* means3d = in.means3d;
  std::stable_sort(order.begin(), order.end(), [&](int64_t a, int64_t b) {
    if (batch_idx[a] != batch_idx[b]) return batch_idx[a] < batch_idx[b];
    return splat::composites_before(means3d + 3 * a, means3d + 3 * b);
  });

  const int64_t num_tiles = batch_size * bin.tiles_per_item;
  std::vector<int64_t> cursor(num_tiles + 1, 0);
  auto for_each_tile = [&](int64_t g, auto&& fn) {
    const Splat2D<T>& s = bin.splats[g];
    const int64_t base = batch_idx[g] * bin.tiles_per_item;
    for (int ty = s.y0 / kTileSize; ty <= s.y1 / kTileSize; ++ty) {
      for (int tx = s.x0 / kTileSize; tx <= s.x1 / kTileSize; ++tx) fn(base + ty * bin.tiles_x + tx);
    }
  };
  for (int64_t g : order) for_each_tile(g, [&](int64_t t) { ++cursor[t + 1]; });
  std::partial_sum(cursor.begin(), cursor.end(), cursor.begin());
  bin.tile_begin = cursor;
  const int64_t instances = bin.gauss_begin[n];
  bin.inst_gauss.resize(instances);
  bin.inst_slot.resize(instances);
  for (int64_t g : order) {
    int64_t slot = bin.gauss_begin[g];
    for_each_tile(g, [&](int64_t t) {
      const int64_t pos = cursor[t]++;
      bin.inst_gauss[pos] = static_cast<int32_t>(g);
      bin.inst_slot[pos] = slot++;
    });
  }
  return bin;
}

// The per-tile kernels of the CPU capability in use (cpu_capability.h).
template <typename T>
TileKernels<T> tile_kernels() {
#if defined(RGD3D_HAVE_CPU_AVX2)
  if (cpu_capability() == CpuCapability::kAvx2) return cpu_avx2::tile_kernels<T>();
#endif
  return cpu_default::tile_kernels<T>();
}

// Asks Linux to back a large, freshly allocated output with transparent huge pages (where THP is in "madvise"
// mode). First-touch page faults otherwise dominate writing a 100 MB map: one fault per 2 MB instead of per 4 kB.
void advise_huge_pages(void* data, size_t bytes) {
#if defined(__linux__) && defined(MADV_HUGEPAGE)
  constexpr uintptr_t kHuge = uintptr_t(2) << 20;
  const auto begin = reinterpret_cast<uintptr_t>(data);
  const uintptr_t first = (begin + kHuge - 1) / kHuge * kHuge, last = (begin + bytes) / kHuge * kHuge;
  if (last > first) madvise(reinterpret_cast<void*>(first), last - first, MADV_HUGEPAGE);  // advice only
#else
  (void)data;
  (void)bytes;
#endif
}

}  // namespace

void check_splat_grid(int64_t batch_size, int64_t height, int64_t width) {
  check(batch_size >= 1, "bev_gaussian_splat: batch_size must be >= 1, got ", batch_size);
  check(height >= 1 && width >= 1, "bev_gaussian_splat: height and width must be >= 1, got ", height, "x", width);
}

template <typename T>
void splat_forward(const SplatInputs<T>& in, const SplatGrid& grid, T* out, T* final_t, int32_t* n_contrib,
                   const ParallelFor& parallel_for) {
  check_splat_grid(grid.batch_size, grid.height, grid.width);
  advise_huge_pages(out, sizeof(T) * grid.batch_size * in.channels * grid.height * grid.width);
  const Binning<T> bin = bin_gaussians(in, grid, parallel_for);
  tile_kernels<T>().forward(bin, in.features, in.channels, grid.batch_size, grid.height, grid.width,
                            static_cast<T>(grid.alpha_min), static_cast<T>(grid.alpha_max),
                            static_cast<T>(grid.t_min), out, final_t, n_contrib, parallel_for);
}

template <typename T>
void splat_backward(const SplatInputs<T>& in, const SplatGrid& grid, const T* grad_out, const T* final_t,
                    const int32_t* n_contrib, T* grad_means2d, T* grad_cov2d, T* grad_opacities, T* grad_features,
                    const ParallelFor& parallel_for) {
  check_splat_grid(grid.batch_size, grid.height, grid.width);
  const Binning<T> bin = bin_gaussians(in, grid, parallel_for);
  tile_kernels<T>().backward(bin, grad_out, in.cov2d, in.features, final_t, n_contrib, in.n, in.channels,
                             grid.batch_size, grid.height, grid.width, static_cast<T>(grid.alpha_min),
                             static_cast<T>(grid.alpha_max), grad_means2d, grad_cov2d, grad_opacities,
                             grad_features, parallel_for);
}

template void splat_forward<float>(const SplatInputs<float>&, const SplatGrid&, float*, float*, int32_t*,
                                   const ParallelFor&);
template void splat_forward<double>(const SplatInputs<double>&, const SplatGrid&, double*, double*, int32_t*,
                                    const ParallelFor&);
template void splat_backward<float>(const SplatInputs<float>&, const SplatGrid&, const float*, const float*,
                                    const int32_t*, float*, float*, float*, float*, const ParallelFor&);
template void splat_backward<double>(const SplatInputs<double>&, const SplatGrid&, const double*, const double*,
                                     const int32_t*, double*, double*, double*, double*, const ParallelFor&);

}  // namespace core
}  // namespace rgd3d_plugin
