// The CPU `radius_neighbors` on raw, contiguous arrays: torch-free, shared by the torch op
// (../radius_neighbors_kernel.cpp) and the OpenVINO op (csrc/openvino/radius_neighbors_op.cpp). The output size
// depends on the data, so it takes two steps: the plan (checks, cell sort, neighbour counts) gives the number of
// pairs, then fill() writes them into the caller's buffers of that size. The per-point scan is
// ops/radius_neighbors_math.h's (shared with CUDA).
#pragma once

#include <cstdint>
#include <vector>

#include "ops/cpu/core/parallel.h"
#include "ops/radius_neighbors_math.h"

namespace rgd3d_plugin {
namespace core {

// Cells are a hair larger than the radius so that rounding in floor((x - min) / cell) can never put two
// points closer than the radius more than one cell apart.
constexpr double kCellSlack = 1.0 + 1e-7;

// Throws ValueError unless the radius is finite and > 0.
void check_radius(double radius);

// The cell grid of points whose coordinates span [lo, hi] (per axis) in frames [batch_min, batch_max]. Throws
// ValueError when a coordinate is not finite (all_finite false), batch_min < 0, or the cell keys would overflow
// int64. The CUDA binding calls it with statistics computed on the device.
radius::Grid make_grid(const double lo[3], const double hi[3], int64_t batch_min, int64_t batch_max,
                       bool all_finite, double radius);

// Step one for xyz [N, 3] and batch_idx [N]: checks (ValueError), cell keys, the (key, index) sort and each
// point's neighbour count. xyz must stay alive until fill(). T: float or double.
template <typename T>
class RadiusNeighborsPlan {
 public:
  RadiusNeighborsPlan(const T* xyz, const int64_t* batch_idx, int64_t n, double radius,
                      const ParallelFor& parallel_for);

  // How many (center, neighbor) pairs there are.
  int64_t total() const { return n_ == 0 ? 0 : ends_[n_ - 1]; }

  // Step two: writes center [total] and neighbor [total], sorted by (center, neighbor); each point is its own
  // neighbour.
  void fill(int64_t* center, int64_t* neighbor, const ParallelFor& parallel_for) const;

 private:
  const T* xyz_;
  int64_t n_;
  radius::Grid grid_;
  std::vector<int64_t> keys_;         // [N] cell key of each point
  std::vector<int64_t> sorted_keys_;  // [N] keys ascending
  std::vector<int64_t> order_;        // [N] point index at each sorted position (ties by index)
  std::vector<int64_t> counts_;       // [N] neighbours of each point
  std::vector<int64_t> ends_;         // [N] inclusive prefix sum of counts_
};

}  // namespace core
}  // namespace rgd3d_plugin
