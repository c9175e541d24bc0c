// Torch binding of the CUDA BEV Gaussian splat: checks, allocation, launches on the current stream.
#include <ATen/Context.h>
#include <ATen/core/Tensor.h>
#include <ATen/ops/empty.h>
#include <ATen/ops/zeros.h>
#include <c10/cuda/CUDAStream.h>
#include <c10/cuda/CUDAGuard.h>
#include <torch/library.h>

#include <limits>
#include <tuple>

#include "ops/bev_gaussian_splat.h"
#include "ops/bev_gaussian_splat_math.h"
#include "ops/cuda/bev_gaussian_splat_kernel.cuh"

namespace rgd3d_plugin {
namespace {

void check_launch(cudaError_t err, const char* stage) {
  TORCH_CHECK(err == cudaSuccess, "bev_gaussian_splat (CUDA, ", stage, "): ", cudaGetErrorString(err));
}

// What the kernels' launch grids and int32 indexing allow, besides the shared check_splat_args.
void check_cuda_inputs(const at::Tensor& features, int64_t batch_size, int64_t height, int64_t width) {
  TORCH_CHECK_VALUE(features.is_cuda(), "bev_gaussian_splat: the CUDA kernel got tensors on ", features.device());
  TORCH_CHECK_TYPE(features.scalar_type() == at::kFloat, "bev_gaussian_splat: the CUDA backend is float32 only, "
                   "got ", features.scalar_type(), " (use the CPU backend or backend='torch' for float64)");
  TORCH_CHECK_VALUE(features.size(0) < std::numeric_limits<int32_t>::max(), "bev_gaussian_splat: ",
                    features.size(0), " Gaussians exceed the CUDA kernel's int32 indexing");
  constexpr int64_t kTile = splat::kTileSize, kMaxGrid = 65535;  // CUDA's limit on gridDim.y and gridDim.z
  TORCH_CHECK_VALUE(batch_size <= kMaxGrid && (height + kTile - 1) / kTile <= kMaxGrid && width < (int64_t(1) << 30),
                    "bev_gaussian_splat: the CUDA kernel takes at most ", kMaxGrid, " frames and ", kMaxGrid * kTile,
                    " rows, got batch_size ", batch_size, " and a ", height, " x ", width, " map");
}

// Per-Gaussian preparation and tile binning, shared by forward and backward.
struct Plan {
  at::Tensor geometry, binning;
  int64_t instances;
};

Plan make_plan(const at::Tensor& means2d, const at::Tensor& cov2d, const at::Tensor& opacities,
               const at::Tensor& means3d, const at::Tensor& batch_idx, int64_t batch_size, int64_t height,
               int64_t width, cudaStream_t stream) {
  const int64_t n = means2d.size(0);
  const auto bytes = means2d.options().dtype(at::kByte);
  Plan plan;
  size_t geometry_bytes = 0;
  check_launch(splat_cuda::geometry_bytes(n, &geometry_bytes), "workspace size");
  plan.geometry = at::empty({static_cast<int64_t>(geometry_bytes)}, bytes);
  auto summary = at::empty({2}, means2d.options().dtype(at::kLong));
  check_launch(splat_cuda::prepare_geometry(means2d.data_ptr<float>(), cov2d.data_ptr<float>(),
                                            opacities.data_ptr<float>(), means3d.data_ptr<float>(),
                                            batch_idx.data_ptr<int64_t>(), n, batch_size, static_cast<int>(height),
                                            static_cast<int>(width), plan.geometry.data_ptr(),
                                            summary.data_ptr<int64_t>(), stream),
               "prepare");
  // The one host sync of the op: the instance buffers are sized by the number of (tile, Gaussian) pairs.
  const at::Tensor host = summary.cpu();
  const int64_t first_bad = host.data_ptr<int64_t>()[1];
  // The same error as the CPU kernel and the torch reference (a second sync, on this error path only).
  TORCH_CHECK_VALUE(first_bad < 0, "bev_gaussian_splat: batch_idx[", first_bad, "] = ",
                    batch_idx[first_bad].item<int64_t>(), " is outside [0, ", batch_size, ")");
  plan.instances = host.data_ptr<int64_t>()[0];
  TORCH_CHECK_VALUE(plan.instances < std::numeric_limits<int32_t>::max(), "bev_gaussian_splat: ", plan.instances,
                    " (tile, Gaussian) pairs exceed the CUDA kernel's int32 indexing");
  constexpr int64_t kTile = splat::kTileSize;
  const int64_t tiles = batch_size * ((height + kTile - 1) / kTile) * ((width + kTile - 1) / kTile);
  size_t binning_bytes = 0;
  check_launch(splat_cuda::binning_bytes(plan.instances, tiles, &binning_bytes), "workspace size");
  plan.binning = at::empty({static_cast<int64_t>(binning_bytes)}, bytes);
  check_launch(splat_cuda::bin_instances(batch_idx.data_ptr<int64_t>(), n, batch_size, static_cast<int>(height),
                                         static_cast<int>(width), plan.geometry.data_ptr(), plan.instances,
                                         plan.binning.data_ptr(), stream),
               "binning");
  return plan;
}

std::tuple<at::Tensor, at::Tensor, at::Tensor> splat_fwd_cuda(const at::Tensor& means2d, const at::Tensor& cov2d,
                                                              const at::Tensor& opacities, const at::Tensor& features,
                                                              const at::Tensor& means3d, const at::Tensor& batch_idx,
                                                              int64_t batch_size, int64_t height, int64_t width,
                                                              double alpha_min, double alpha_max, double t_min) {
  check_splat_args(means2d, cov2d, opacities, features, means3d, batch_idx, batch_size, height, width);
  check_cuda_inputs(features, batch_size, height, width);
  const c10::cuda::CUDAGuard guard(features.device());
  const cudaStream_t stream = c10::cuda::getCurrentCUDAStream();  // what at::cuda::getCurrentCUDAStream() returns
  const auto m2 = means2d.contiguous(), cv = cov2d.contiguous(), op = opacities.contiguous();
  const auto ft = features.contiguous(), m3 = means3d.contiguous(), bi = batch_idx.contiguous();
  const Plan plan = make_plan(m2, cv, op, m3, bi, batch_size, height, width, stream);
  const int64_t channels = features.size(1);
  auto out = at::empty({batch_size, channels, height, width}, features.options());
  auto final_t = at::empty({batch_size, height, width}, features.options());
  auto n_contrib = at::empty({batch_size, height, width}, features.options().dtype(at::kInt));
  check_launch(splat_cuda::render_forward(plan.geometry.data_ptr(), plan.binning.data_ptr(), m2.size(0),
                                          plan.instances, ft.data_ptr<float>(), channels, batch_size,
                                          static_cast<int>(height), static_cast<int>(width),
                                          static_cast<float>(alpha_min), static_cast<float>(alpha_max),
                                          static_cast<float>(t_min), out.data_ptr<float>(), final_t.data_ptr<float>(),
                                          n_contrib.data_ptr<int32_t>(), stream),
               "forward");
  return {out, final_t, n_contrib};
}

std::tuple<at::Tensor, at::Tensor, at::Tensor, at::Tensor> splat_bwd_cuda(
    const at::Tensor& grad_out, const at::Tensor& means2d, const at::Tensor& cov2d, const at::Tensor& opacities,
    const at::Tensor& features, const at::Tensor& means3d, const at::Tensor& batch_idx, const at::Tensor& final_t,
    const at::Tensor& n_contrib, int64_t batch_size, int64_t height, int64_t width, double alpha_min,
    double alpha_max) {
  check_splat_args(means2d, cov2d, opacities, features, means3d, batch_idx, batch_size, height, width);
  check_splat_bwd_args(grad_out, features, final_t, n_contrib, batch_size, height, width);
  check_cuda_inputs(features, batch_size, height, width);
  at::globalContext().alertNotDeterministic("_bev_gaussian_splat_bwd (CUDA): gradients are summed with atomicAdd");
  const c10::cuda::CUDAGuard guard(features.device());
  const cudaStream_t stream = c10::cuda::getCurrentCUDAStream();  // what at::cuda::getCurrentCUDAStream() returns
  const auto m2 = means2d.contiguous(), cv = cov2d.contiguous(), op = opacities.contiguous();
  const auto ft = features.contiguous(), m3 = means3d.contiguous(), bi = batch_idx.contiguous();
  const auto go = grad_out.contiguous(), fin = final_t.contiguous(), nc = n_contrib.contiguous();
  const Plan plan = make_plan(m2, cv, op, m3, bi, batch_size, height, width, stream);
  const int64_t n = m2.size(0), channels = features.size(1);
  auto grad_means2d = at::zeros({n, 2}, features.options());
  auto grad_conic = at::zeros({n, 3}, features.options());
  auto grad_cov2d = at::empty({n, 3}, features.options());
  auto grad_opacities = at::zeros({n}, features.options());
  auto grad_features = at::zeros({n, channels}, features.options());
  check_launch(splat_cuda::render_backward(plan.geometry.data_ptr(), plan.binning.data_ptr(), n, plan.instances,
                                           cv.data_ptr<float>(), ft.data_ptr<float>(), go.data_ptr<float>(),
                                           fin.data_ptr<float>(), nc.data_ptr<int32_t>(), channels, batch_size,
                                           static_cast<int>(height), static_cast<int>(width),
                                           static_cast<float>(alpha_min), static_cast<float>(alpha_max),
                                           grad_means2d.data_ptr<float>(), grad_conic.data_ptr<float>(),
                                           grad_cov2d.data_ptr<float>(), grad_opacities.data_ptr<float>(),
                                           grad_features.data_ptr<float>(), stream),
               "backward");
  return {grad_means2d, grad_cov2d, grad_opacities, grad_features};
}

}  // namespace

TORCH_LIBRARY_IMPL(rgd3d_plugin, CUDA, m) {
  m.impl("_bev_gaussian_splat_fwd", &splat_fwd_cuda);
  m.impl("_bev_gaussian_splat_bwd", &splat_bwd_cuda);
}

}  // namespace rgd3d_plugin
