// CPU kernels of the BEV Gaussian splat: tile binning here, then per-tile compositing in parallel over tiles
// (capability/bev_gaussian_splat_tiles.cpp, the variant for this CPU). Deterministic: the forward composites each
// pixel in a fixed order, and the backward writes each (tile, Gaussian) instance's partial gradients into its own
// slot, reduced per Gaussian in tile order.
#include <ATen/ATen.h>
#include <ATen/Dispatch.h>
#include <ATen/Parallel.h>
#include <torch/library.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <tuple>
#include <type_traits>
#include <vector>

#if defined(__linux__)
#include <sys/mman.h>
#endif

#include "ops/bev_gaussian_splat.h"
#include "ops/bev_gaussian_splat_math.h"
#include "ops/cpu/bev_gaussian_splat_tiles.h"
#include "ops/cpu/cpu_capability.h"

namespace rgd3d_plugin {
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
Binning<T> bin_gaussians(const T* means2d, const T* cov2d, const T* opacities, const T* means3d,
                         const int64_t* batch_idx, int64_t n, int64_t batch_size, int64_t height, int64_t width,
                         double alpha_min) {
  for (int64_t i = 0; i < n; ++i) {  // every backend raises this, even when Python skips its value checks
    TORCH_CHECK_VALUE(batch_idx[i] >= 0 && batch_idx[i] < batch_size, "bev_gaussian_splat: batch_idx[", i, "] = ",
                      batch_idx[i], " is outside [0, ", batch_size, ")");
  }
  Binning<T> bin;
  bin.tiles_x = (width + kTileSize - 1) / kTileSize;
  bin.tiles_per_item = bin.tiles_x * ((height + kTileSize - 1) / kTileSize);
  bin.splats.resize(n);
  bin.reach.resize(n);
  std::vector<int64_t> touched(n);
  at::parallel_for(0, n, 2048, [&](int64_t lo, int64_t hi) {
    for (int64_t i = lo; i < hi; ++i) {
      Splat2D<T>& s = bin.splats[i];
      const bool hit = splat::prepare_splat(means2d[2 * i], means2d[2 * i + 1], cov2d[3 * i], cov2d[3 * i + 1],
                                            cov2d[3 * i + 2], opacities[i], static_cast<int>(height),
                                            static_cast<int>(width), &s);
      bin.reach[i] = hit ? row_reach(s, alpha_min) : 0.0;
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
void advise_huge_pages(const at::Tensor& t) {
#if defined(__linux__) && defined(MADV_HUGEPAGE)
  constexpr uintptr_t kHuge = uintptr_t(2) << 20;
  const auto begin = reinterpret_cast<uintptr_t>(t.data_ptr());
  const uintptr_t first = (begin + kHuge - 1) / kHuge * kHuge, last = (begin + t.nbytes()) / kHuge * kHuge;
  if (last > first) madvise(reinterpret_cast<void*>(first), last - first, MADV_HUGEPAGE);  // advice only
#else
  (void)t;
#endif
}

std::tuple<at::Tensor, at::Tensor, at::Tensor> splat_fwd_cpu(const at::Tensor& means2d, const at::Tensor& cov2d,
                                                             const at::Tensor& opacities, const at::Tensor& features,
                                                             const at::Tensor& means3d, const at::Tensor& batch_idx,
                                                             int64_t batch_size, int64_t height, int64_t width,
                                                             double alpha_min, double alpha_max, double t_min) {
  check_splat_args(means2d, cov2d, opacities, features, means3d, batch_idx, batch_size, height, width);
  const int64_t n = features.size(0), channels = features.size(1);
  auto out = at::empty({batch_size, channels, height, width}, features.options());
  advise_huge_pages(out);
  auto final_t = at::empty({batch_size, height, width}, features.options());
  auto n_contrib = at::empty({batch_size, height, width}, features.options().dtype(at::kInt));
  const auto m2 = means2d.contiguous(), cv = cov2d.contiguous(), op = opacities.contiguous();
  const auto ft = features.contiguous(), m3 = means3d.contiguous(), bi = batch_idx.contiguous();
  AT_DISPATCH_FLOATING_TYPES(features.scalar_type(), "bev_gaussian_splat_fwd_cpu", [&] {
    const auto bin = bin_gaussians<scalar_t>(m2.data_ptr<scalar_t>(), cv.data_ptr<scalar_t>(),
                                             op.data_ptr<scalar_t>(), m3.data_ptr<scalar_t>(),
                                             bi.data_ptr<int64_t>(), n, batch_size, height, width,
                                             alpha_min);
    tile_kernels<scalar_t>().forward(bin, ft.data_ptr<scalar_t>(), channels, batch_size, height, width,
                                     static_cast<scalar_t>(alpha_min), static_cast<scalar_t>(alpha_max),
                                     static_cast<scalar_t>(t_min), out.data_ptr<scalar_t>(),
                                     final_t.data_ptr<scalar_t>(), n_contrib.data_ptr<int32_t>());
  });
  return {out, final_t, n_contrib};
}

std::tuple<at::Tensor, at::Tensor, at::Tensor, at::Tensor> splat_bwd_cpu(
    const at::Tensor& grad_out, const at::Tensor& means2d, const at::Tensor& cov2d, const at::Tensor& opacities,
    const at::Tensor& features, const at::Tensor& means3d, const at::Tensor& batch_idx, const at::Tensor& final_t,
    const at::Tensor& n_contrib, int64_t batch_size, int64_t height, int64_t width, double alpha_min,
    double alpha_max) {
  check_splat_args(means2d, cov2d, opacities, features, means3d, batch_idx, batch_size, height, width);
  check_splat_bwd_args(grad_out, features, final_t, n_contrib, batch_size, height, width);
  const int64_t n = features.size(0), channels = features.size(1);
  auto grad_means2d = at::empty({n, 2}, features.options());
  auto grad_cov2d = at::empty({n, 3}, features.options());
  auto grad_opacities = at::empty({n}, features.options());
  auto grad_features = at::empty({n, channels}, features.options());
  const auto m2 = means2d.contiguous(), cv = cov2d.contiguous(), op = opacities.contiguous();
  const auto ft = features.contiguous(), m3 = means3d.contiguous(), bi = batch_idx.contiguous();
  const auto go = grad_out.contiguous(), fin = final_t.contiguous(), nc = n_contrib.contiguous();
  AT_DISPATCH_FLOATING_TYPES(features.scalar_type(), "bev_gaussian_splat_bwd_cpu", [&] {
    const auto bin = bin_gaussians<scalar_t>(m2.data_ptr<scalar_t>(), cv.data_ptr<scalar_t>(),
                                             op.data_ptr<scalar_t>(), m3.data_ptr<scalar_t>(),
                                             bi.data_ptr<int64_t>(), n, batch_size, height, width,
                                             alpha_min);
    tile_kernels<scalar_t>().backward(bin, go.data_ptr<scalar_t>(), cv.data_ptr<scalar_t>(), ft.data_ptr<scalar_t>(),
                                      fin.data_ptr<scalar_t>(), nc.data_ptr<int32_t>(), n, channels, batch_size,
                                      height, width, static_cast<scalar_t>(alpha_min),
                                      static_cast<scalar_t>(alpha_max), grad_means2d.data_ptr<scalar_t>(),
                                      grad_cov2d.data_ptr<scalar_t>(), grad_opacities.data_ptr<scalar_t>(),
                                      grad_features.data_ptr<scalar_t>());
  });
  return {grad_means2d, grad_cov2d, grad_opacities, grad_features};
}

}  // namespace

TORCH_LIBRARY_IMPL(rgd3d_plugin, CPU, m) {
  m.impl("_bev_gaussian_splat_fwd", &splat_fwd_cpu);
  m.impl("_bev_gaussian_splat_bwd", &splat_bwd_cpu);
}

}  // namespace rgd3d_plugin
