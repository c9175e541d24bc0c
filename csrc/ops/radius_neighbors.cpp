// Schema of `radius_neighbors`, the input checks its kernels share, and the CUDA binding's set-up on the device
// (radius_neighbors.h). Kernels: cpu/radius_neighbors_kernel.cpp (the torch adapter of the torch-free core),
// cuda/radius_neighbors_cuda.cpp (binding of cuda/radius_neighbors_kernel.cu); fake kernel:
// rgd3d_plugin/ops/radius_neighbors.py.
#include "ops/radius_neighbors.h"

#include <ATen/ops/cat.h>
#include <torch/library.h>

#include <tuple>

#include "ops/cpu/core/radius_neighbors_core.h"
#include "ops/torch_core_bridge.h"

namespace rgd3d_plugin {
namespace radius {

void check_inputs(const at::Tensor& xyz, const at::Tensor& batch_idx) {
  TORCH_CHECK_VALUE(xyz.dim() == 2 && xyz.size(1) == 3, "radius_neighbors: xyz must have shape [N, 3], got ",
                    xyz.sizes());
  TORCH_CHECK_TYPE(xyz.scalar_type() == at::kFloat || xyz.scalar_type() == at::kDouble,
                   "radius_neighbors: xyz must be float32 or float64, got ", xyz.scalar_type());
  TORCH_CHECK_VALUE(batch_idx.dim() == 1 && batch_idx.size(0) == xyz.size(0),
                    "radius_neighbors: batch_idx must have shape [N] = [", xyz.size(0), "], got ",
                    batch_idx.sizes());
  TORCH_CHECK_TYPE(batch_idx.scalar_type() == at::kLong, "radius_neighbors: batch_idx must be int64, got ",
                   batch_idx.scalar_type());
  TORCH_CHECK_VALUE(batch_idx.device() == xyz.device(), "radius_neighbors: batch_idx is on ", batch_idx.device(),
                    " but xyz is on ", xyz.device());
}

Prepared prepare(const at::Tensor& xyz, const at::Tensor& batch_idx, double radius) {
  check_inputs(xyz, batch_idx);
  call_core([&] { core::check_radius(radius); });
  Prepared prep;
  prep.n = xyz.size(0);
  prep.xyz = xyz.contiguous();
  prep.grid = Grid{1, 1, 1, radius * radius};
  if (prep.n == 0) return prep;

  const at::Tensor batch = batch_idx.contiguous();
  const at::Tensor xyz64 = prep.xyz.to(at::kDouble);
  const at::Tensor lo = xyz64.amin(0);
  // One transfer for everything the host needs: bounds, batch range, finiteness.
  const at::Tensor stats = at::cat({lo, xyz64.amax(0), batch.min().to(at::kDouble).view(1),
                                    batch.max().to(at::kDouble).view(1),
                                    xyz64.isfinite().all().to(at::kDouble).view(1)})
                               .cpu();
  const double* s = stats.data_ptr<double>();
  prep.grid = call_core([&] {
    return core::make_grid(s, s + 3, static_cast<int64_t>(s[6]), static_cast<int64_t>(s[7]), s[8] == 1.0, radius);
  });
  const double cell = radius * core::kCellSlack;
  const int64_t dims[3] = {prep.grid.nx, prep.grid.ny, prep.grid.nz};

  const at::Tensor cells = xyz64.sub(lo).div(cell).floor().to(at::kLong);  // [N, 3] (x, y, z)
  // ((b * nz + z) * ny + y) * nx + x
  prep.keys = batch.mul(dims[2]).add(cells.select(1, 2)).mul(dims[1]).add(cells.select(1, 1)).mul(dims[0])
                  .add(cells.select(1, 0))
                  .contiguous();
  auto sorted = prep.keys.sort(/*stable=*/true, /*dim=*/0, /*descending=*/false);
  prep.sorted_keys = std::get<0>(sorted).contiguous();
  prep.order = std::get<1>(sorted).contiguous();
  return prep;
}

}  // namespace radius

TORCH_LIBRARY_FRAGMENT(rgd3d_plugin, m) {
  // Every (center, neighbor) pair of points of the same batch item closer than `radius` in 3D (each point is its
  // own neighbour), sorted by (center, neighbor).
  m.def("radius_neighbors(Tensor xyz, Tensor batch_idx, float radius) -> (Tensor, Tensor)");
}

}  // namespace rgd3d_plugin
