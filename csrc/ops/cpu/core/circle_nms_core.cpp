// CPU `circle_nms` core (circle_nms_core.h): rows in parallel, each a sequential greedy scan (its candidates are
// few: the head's top-k per task), so the output is deterministic.
#include "ops/cpu/core/circle_nms_core.h"

#include <algorithm>
#include <vector>

#include "ops/circle_nms_math.h"
#include "ops/cpu/core/errors.h"

namespace rgd3d_plugin {
namespace core {
namespace {

// Keeps, in index order, each candidate still standing, and removes the later ones within the threshold.
template <typename T>
void suppress_row(const T* centers, const bool* valid, int64_t k, T thresh, int64_t post_max_size, bool* keep) {
  std::vector<char> remaining(valid, valid + k);
  int64_t kept = 0;
  for (int64_t i = 0; i < k && kept < post_max_size; ++i) {
    if (!remaining[i]) continue;
    keep[i] = true;
    ++kept;
    const T x = centers[2 * i], y = centers[2 * i + 1];
    for (int64_t j = i + 1; j < k; ++j) {
      if (remaining[j] && nms::squared_distance(centers[2 * j] - x, centers[2 * j + 1] - y) <= thresh) {
        remaining[j] = 0;
      }
    }
  }
}

}  // namespace

void check_circle_nms_args(int64_t post_max_size) {
  check(post_max_size >= 0, "circle_nms: post_max_size must be >= 0, got ", post_max_size);
}

template <typename T>
void circle_nms(const T* centers, const bool* valid, int64_t batch, int64_t k, double dist_thresh,
                int64_t post_max_size, bool* keep, const ParallelFor& parallel_for) {
  check_circle_nms_args(post_max_size);
  std::fill(keep, keep + batch * k, false);
  if (batch == 0 || k == 0) return;
  const T thresh = static_cast<T>(dist_thresh);
  parallel_for(0, batch, 1, [&](int64_t begin, int64_t end) {
    for (int64_t row = begin; row < end; ++row) {
      suppress_row(centers + row * k * 2, valid + row * k, k, thresh, post_max_size, keep + row * k);
    }
  });
}

template void circle_nms<float>(const float*, const bool*, int64_t, int64_t, double, int64_t, bool*,
                                const ParallelFor&);
template void circle_nms<double>(const double*, const bool*, int64_t, int64_t, double, int64_t, bool*,
                                 const ParallelFor&);

}  // namespace core
}  // namespace rgd3d_plugin
