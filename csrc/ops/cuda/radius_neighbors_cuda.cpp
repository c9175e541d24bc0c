// Thin torch binding of the CUDA `radius_neighbors`: set-up and cell sort through ATen (on the device), the
// two kernels of radius_neighbors_kernel.cu on the current stream, then one sort of (center, neighbor) keys
// so that the output order is the same as the CPU backend's.
#include <ATen/Dispatch.h>
#include <ATen/core/Tensor.h>
#include <ATen/ops/empty.h>
#include <c10/cuda/CUDAStream.h>
#include <c10/cuda/CUDAGuard.h>
#include <torch/library.h>

#include <tuple>

#include "ops/cuda/radius_neighbors_kernel.cuh"
#include "ops/radius_neighbors.h"

namespace rgd3d_plugin {
namespace radius {
namespace {

void check_launch(cudaError_t err, const char* what) {
  TORCH_CHECK(err == cudaSuccess, "radius_neighbors (CUDA): ", what, " kernel failed: ", cudaGetErrorString(err));
}

std::tuple<at::Tensor, at::Tensor> radius_neighbors_cuda(const at::Tensor& xyz, const at::Tensor& batch_idx,
                                                         double radius) {
  TORCH_CHECK_VALUE(xyz.is_cuda(), "radius_neighbors (CUDA): xyz must be a CUDA tensor");
  const c10::cuda::CUDAGuard guard(xyz.device());
  Prepared prep = prepare(xyz, batch_idx, radius);
  const auto long_opts = xyz.options().dtype(at::kLong);
  if (prep.n == 0) return {at::empty({0}, long_opts), at::empty({0}, long_opts)};
  const int64_t n = prep.n;
  const cudaStream_t stream = c10::cuda::getCurrentCUDAStream().stream();
  at::Tensor counts = at::empty({n}, long_opts);
  AT_DISPATCH_FLOATING_TYPES(prep.xyz.scalar_type(), "radius_neighbors_cuda_count", [&] {
    check_launch(launch_count<scalar_t>(n, prep.xyz.data_ptr<scalar_t>(), prep.keys.data_ptr<int64_t>(),
                                        prep.sorted_keys.data_ptr<int64_t>(), prep.order.data_ptr<int64_t>(),
                                        prep.grid, counts.data_ptr<int64_t>(), stream),
                 "count");
  });
  const at::Tensor ends = counts.cumsum(0);
  const int64_t total = ends[n - 1].item<int64_t>();  // the data-dependent output size: one host sync
  at::Tensor center = at::empty({total}, long_opts);
  at::Tensor neighbor = at::empty({total}, long_opts);
  AT_DISPATCH_FLOATING_TYPES(prep.xyz.scalar_type(), "radius_neighbors_cuda_fill", [&] {
    check_launch(launch_fill<scalar_t>(n, prep.xyz.data_ptr<scalar_t>(), prep.keys.data_ptr<int64_t>(),
                                       prep.sorted_keys.data_ptr<int64_t>(), prep.order.data_ptr<int64_t>(),
                                       prep.grid, counts.data_ptr<int64_t>(), ends.data_ptr<int64_t>(),
                                       center.data_ptr<int64_t>(), neighbor.data_ptr<int64_t>(), stream),
                 "fill");
  });
  // Each centre's slice is filled in cell order; one sort of the unique keys center * N + neighbor orders them.
  const at::Tensor pair_keys = std::get<0>(center.mul(n).add(neighbor).sort());
  return {pair_keys.floor_divide(n), pair_keys.remainder(n)};
}

}  // namespace

TORCH_LIBRARY_IMPL(rgd3d_plugin, CUDA, m) { m.impl("radius_neighbors", &radius_neighbors_cuda); }

}  // namespace radius
}  // namespace rgd3d_plugin
