// CPU `radius_neighbors` core (radius_neighbors_core.h): cell sort, then two passes over the points in parallel,
// count and fill, each writing only its own slice, so the output is deterministic.
#include "ops/cpu/core/radius_neighbors_core.h"

#include <algorithm>
#include <cmath>
#include <numeric>

#include "ops/cpu/core/errors.h"

namespace rgd3d_plugin {
namespace core {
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

}  // namespace

void check_radius(double radius) {
  check(std::isfinite(radius) && radius > 0, "radius_neighbors: radius must be finite and > 0, got ", radius);
}

radius::Grid make_grid(const double lo[3], const double hi[3], int64_t batch_min, int64_t batch_max,
                       bool all_finite, double radius) {
  check(all_finite, "radius_neighbors: xyz contains NaN or Inf");
  check(batch_min >= 0, "radius_neighbors: batch_idx must be >= 0, got ", batch_min);
  const double cell = radius * kCellSlack;
  int64_t dims[3];
  double total = static_cast<double>(batch_max) + 1;
  for (int a = 0; a < 3; ++a) {
    dims[a] = static_cast<int64_t>(std::floor((hi[a] - lo[a]) / cell)) + 1;
    total *= static_cast<double>(dims[a]);
  }
  check(total < 4.0e18, "radius_neighbors: radius ", radius,
        " is too small for the extent of xyz (the cell keys would overflow int64)");
  return radius::Grid{dims[0], dims[1], dims[2], radius * radius};
}

template <typename T>
RadiusNeighborsPlan<T>::RadiusNeighborsPlan(const T* xyz, const int64_t* batch_idx, int64_t n, double radius,
                                            const ParallelFor& parallel_for)
    : xyz_(xyz), n_(n), grid_{1, 1, 1, radius * radius} {
  check_radius(radius);
  if (n == 0) return;
  double lo[3], hi[3];
  bool all_finite = true;
  for (int a = 0; a < 3; ++a) lo[a] = hi[a] = static_cast<double>(xyz[a]);
  int64_t batch_min = batch_idx[0], batch_max = batch_idx[0];
  for (int64_t i = 0; i < n; ++i) {
    for (int a = 0; a < 3; ++a) {
      const double x = static_cast<double>(xyz[3 * i + a]);
      all_finite = all_finite && std::isfinite(x);
      lo[a] = std::min(lo[a], x);
      hi[a] = std::max(hi[a], x);
    }
    batch_min = std::min(batch_min, batch_idx[i]);
    batch_max = std::max(batch_max, batch_idx[i]);
  }
  grid_ = make_grid(lo, hi, batch_min, batch_max, all_finite, radius);

  const double cell = radius * kCellSlack;
  keys_.resize(n);
  for (int64_t i = 0; i < n; ++i) {
    int64_t c[3];
    for (int a = 0; a < 3; ++a) {
      c[a] = static_cast<int64_t>(std::floor((static_cast<double>(xyz[3 * i + a]) - lo[a]) / cell));
    }
    keys_[i] = ((batch_idx[i] * grid_.nz + c[2]) * grid_.ny + c[1]) * grid_.nx + c[0];
  }
  order_.resize(n);
  std::iota(order_.begin(), order_.end(), int64_t{0});
  std::sort(order_.begin(), order_.end(), [&](int64_t a, int64_t b) {  // a stable sort by key
    return keys_[a] != keys_[b] ? keys_[a] < keys_[b] : a < b;
  });
  sorted_keys_.resize(n);
  for (int64_t k = 0; k < n; ++k) sorted_keys_[k] = keys_[order_[k]];

  counts_.resize(n);
  parallel_for(0, n, kGrain, [&](int64_t begin, int64_t end) {
    CursorLocator locate(sorted_keys_.data(), n);
    for (int64_t k = begin; k < end; ++k) {
      const int64_t i = order_[k];  // sorted order: neighbouring centers share cells, so searches hit cache
      radius::CountSink sink;
      radius::scan_neighbors(i, n, xyz, keys_.data(), sorted_keys_.data(), order_.data(), grid_, locate, sink);
      counts_[i] = sink.count;
    }
  });
  ends_.resize(n);
  std::partial_sum(counts_.begin(), counts_.end(), ends_.begin());
}

template <typename T>
void RadiusNeighborsPlan<T>::fill(int64_t* center, int64_t* neighbor, const ParallelFor& parallel_for) const {
  const int64_t n = n_;
  parallel_for(0, n, kGrain, [&](int64_t begin, int64_t end) {
    CursorLocator locate(sorted_keys_.data(), n);
    for (int64_t k = begin; k < end; ++k) {
      const int64_t i = order_[k];
      const int64_t start = ends_[i] - counts_[i];
      radius::FillSink sink{neighbor + start};
      radius::scan_neighbors(i, n, xyz_, keys_.data(), sorted_keys_.data(), order_.data(), grid_, locate, sink);
      std::sort(neighbor + start, neighbor + ends_[i]);
      std::fill(center + start, center + ends_[i], i);
    }
  });
}

template class RadiusNeighborsPlan<float>;
template class RadiusNeighborsPlan<double>;

}  // namespace core
}  // namespace rgd3d_plugin
