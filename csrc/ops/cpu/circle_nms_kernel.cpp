// CPU backend of `circle_nms`: rows in parallel, each a sequential greedy scan (its candidates are few: the
// head's top-k per task), so the output is deterministic.
#include <ATen/ATen.h>
#include <ATen/Parallel.h>
#include <torch/library.h>

#include <vector>

#include "ops/circle_nms.h"

namespace rgd3d_plugin {
namespace {

// Keeps, in index order, each candidate still standing, and removes the later ones within the threshold.
template <typename scalar_t>
void suppress_row(const scalar_t* centers, const bool* valid, int64_t k, scalar_t thresh, int64_t post_max_size,
                  bool* keep) {
  std::vector<char> remaining(valid, valid + k);
  int64_t kept = 0;
  for (int64_t i = 0; i < k && kept < post_max_size; ++i) {
    if (!remaining[i]) continue;
    keep[i] = true;
    ++kept;
    const scalar_t x = centers[2 * i], y = centers[2 * i + 1];
    for (int64_t j = i + 1; j < k; ++j) {
      if (remaining[j] && nms::squared_distance(centers[2 * j] - x, centers[2 * j + 1] - y) <= thresh) {
        remaining[j] = 0;
      }
    }
  }
}

at::Tensor circle_nms_cpu(const at::Tensor& centers, const at::Tensor& valid, double dist_thresh,
                          int64_t post_max_size) {
  TORCH_CHECK_VALUE(centers.device().is_cpu(), "circle_nms (CPU): centers must be a CPU tensor");
  nms::check_inputs(centers, valid, post_max_size);
  const int64_t b = centers.size(0), k = centers.size(1);
  at::Tensor keep = at::zeros({b, k}, valid.options());
  if (b == 0 || k == 0) return keep;
  const at::Tensor c = centers.contiguous();
  const at::Tensor v = valid.contiguous();
  const bool* valid_ptr = v.data_ptr<bool>();
  bool* keep_ptr = keep.data_ptr<bool>();
  AT_DISPATCH_FLOATING_TYPES(c.scalar_type(), "circle_nms_cpu", [&] {
    const scalar_t* p = c.data_ptr<scalar_t>();
    // The torch reference compares in the centres' dtype: the threshold is rounded to it first.
    const scalar_t thresh = static_cast<scalar_t>(dist_thresh);
    at::parallel_for(0, b, 1, [&](int64_t begin, int64_t end) {
      for (int64_t row = begin; row < end; ++row) {
        suppress_row(p + row * k * 2, valid_ptr + row * k, k, thresh, post_max_size, keep_ptr + row * k);
      }
    });
  });
  return keep;
}

}  // namespace

TORCH_LIBRARY_IMPL(rgd3d_plugin, CPU, m) { m.impl("circle_nms", &circle_nms_cpu); }

}  // namespace rgd3d_plugin
