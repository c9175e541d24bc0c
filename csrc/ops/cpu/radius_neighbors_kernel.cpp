// CPU backend of `radius_neighbors`: cell sort (csrc/ops/radius_neighbors.h), then two passes over the
// points in parallel, count and fill, each writing only its own slice, so the output is deterministic.
#include <ATen/ATen.h>
#include <ATen/Parallel.h>
#include <torch/library.h>

#include <algorithm>
#include <tuple>

#include "ops/radius_neighbors.h"

namespace rgd3d_plugin {
namespace {

constexpr int64_t kGrain = 256;

// Within one chunk the centres come in ascending key order, so each of the 9 rows' first keys only grows:
// one binary search per row starts the chunk, then every row's cursor just moves forward (amortised O(1)).
class CursorLocator {
 public:
  CursorLocator(const int64_t* sorted_keys, int64_t n) : sorted_keys_(sorted_keys), n_(n) {
    std::fill(cursor_, cursor_ + 9, int64_t{-1});
  }

  int64_t operator()(int row, int64_t lo) {
    int64_t& k = cursor_[row];
    if (k < 0) {
      k = radius::lower_bound(sorted_keys_, n_, lo);
    } else {
      while (k < n_ && sorted_keys_[k] < lo) ++k;
    }
    return k;
  }

 private:
  const int64_t* sorted_keys_;
  int64_t n_;
  int64_t cursor_[9];
};

std::tuple<at::Tensor, at::Tensor> radius_neighbors_cpu(const at::Tensor& xyz, const at::Tensor& batch_idx,
                                                        double radius) {
  TORCH_CHECK_VALUE(xyz.device().is_cpu(), "radius_neighbors (CPU): xyz must be a CPU tensor");
  radius::Prepared prep = radius::prepare(xyz, batch_idx, radius);
  const auto long_opts = xyz.options().dtype(at::kLong);
  if (prep.n == 0) return {at::empty({0}, long_opts), at::empty({0}, long_opts)};
  const int64_t n = prep.n;
  const int64_t* keys = prep.keys.data_ptr<int64_t>();
  const int64_t* sorted_keys = prep.sorted_keys.data_ptr<int64_t>();
  const int64_t* order = prep.order.data_ptr<int64_t>();
  const radius::Grid grid = prep.grid;

  at::Tensor counts = at::empty({n}, long_opts);
  int64_t* count_ptr = counts.data_ptr<int64_t>();
  AT_DISPATCH_FLOATING_TYPES(prep.xyz.scalar_type(), "radius_neighbors_cpu_count", [&] {
    const scalar_t* p = prep.xyz.data_ptr<scalar_t>();
    at::parallel_for(0, n, kGrain, [&](int64_t begin, int64_t end) {
      CursorLocator locate(sorted_keys, n);
      for (int64_t k = begin; k < end; ++k) {
        const int64_t i = order[k];  // sorted order: neighbouring centers share cells, so searches hit cache
        radius::CountSink sink;
        radius::scan_neighbors(i, n, p, keys, sorted_keys, order, grid, locate, sink);
        count_ptr[i] = sink.count;
      }
    });
  });
  const at::Tensor ends = counts.cumsum(0);
  const int64_t* end_ptr = ends.data_ptr<int64_t>();
  const int64_t total = end_ptr[n - 1];
  at::Tensor center = at::empty({total}, long_opts);
  at::Tensor neighbor = at::empty({total}, long_opts);
  int64_t* center_ptr = center.data_ptr<int64_t>();
  int64_t* neighbor_ptr = neighbor.data_ptr<int64_t>();
  AT_DISPATCH_FLOATING_TYPES(prep.xyz.scalar_type(), "radius_neighbors_cpu_fill", [&] {
    const scalar_t* p = prep.xyz.data_ptr<scalar_t>();
    at::parallel_for(0, n, kGrain, [&](int64_t begin, int64_t end) {
      CursorLocator locate(sorted_keys, n);
      for (int64_t k = begin; k < end; ++k) {
        const int64_t i = order[k];
        const int64_t start = end_ptr[i] - count_ptr[i];
        radius::FillSink sink{neighbor_ptr + start};
        radius::scan_neighbors(i, n, p, keys, sorted_keys, order, grid, locate, sink);
        std::sort(neighbor_ptr + start, neighbor_ptr + end_ptr[i]);
        std::fill(center_ptr + start, center_ptr + end_ptr[i], i);
      }
    });
  });
  return {center, neighbor};
}

}  // namespace

TORCH_LIBRARY_IMPL(rgd3d_plugin, CPU, m) { m.impl("radius_neighbors", &radius_neighbors_cpu); }

}  // namespace rgd3d_plugin
