// CPU kernels of the BEV Gaussian splat: the torch adapter of the torch-free core (core/bev_gaussian_splat_core.h,
// which bins, composites and differentiates): checks, output tensors, contiguous inputs, at::parallel_for.
#include <ATen/Dispatch.h>
#include <ATen/core/Tensor.h>
#include <ATen/ops/empty.h>
#include <torch/library.h>

#include <tuple>
#include <vector>

#include "ops/bev_gaussian_splat.h"
#include "ops/cpu/core/bev_gaussian_splat_core.h"
#include "ops/torch_core_bridge.h"

namespace rgd3d_plugin {
namespace {

// The core's view of contiguous copies of the inputs (`keep` owns them for the call).
template <typename T>
core::SplatInputs<T> splat_inputs(const at::Tensor& means2d, const at::Tensor& cov2d, const at::Tensor& opacities,
                                  const at::Tensor& features, const at::Tensor& means3d, const at::Tensor& batch_idx,
                                  std::vector<at::Tensor>* keep) {
  *keep = {means2d.contiguous(), cov2d.contiguous(), opacities.contiguous(), features.contiguous(),
           means3d.contiguous(), batch_idx.contiguous()};
  const auto& k = *keep;
  return {k[0].data_ptr<T>(), k[1].data_ptr<T>(), k[2].data_ptr<T>(), k[3].data_ptr<T>(), k[4].data_ptr<T>(),
          k[5].data_ptr<int64_t>(), features.size(0), features.size(1)};
}

std::tuple<at::Tensor, at::Tensor, at::Tensor> splat_fwd_cpu(const at::Tensor& means2d, const at::Tensor& cov2d,
                                                             const at::Tensor& opacities, const at::Tensor& features,
                                                             const at::Tensor& means3d, const at::Tensor& batch_idx,
                                                             int64_t batch_size, int64_t height, int64_t width,
                                                             double alpha_min, double alpha_max, double t_min) {
  check_splat_args(means2d, cov2d, opacities, features, means3d, batch_idx, batch_size, height, width);
  const int64_t channels = features.size(1);
  auto out = at::empty({batch_size, channels, height, width}, features.options());
  auto final_t = at::empty({batch_size, height, width}, features.options());
  auto n_contrib = at::empty({batch_size, height, width}, features.options().dtype(at::kInt));
  const core::SplatGrid grid{batch_size, height, width, alpha_min, alpha_max, t_min};
  AT_DISPATCH_FLOATING_TYPES(features.scalar_type(), "bev_gaussian_splat_fwd_cpu", [&] {
    std::vector<at::Tensor> keep;
    const auto in = splat_inputs<scalar_t>(means2d, cov2d, opacities, features, means3d, batch_idx, &keep);
    call_core([&] {
      core::splat_forward<scalar_t>(in, grid, out.data_ptr<scalar_t>(), final_t.data_ptr<scalar_t>(),
                                    n_contrib.data_ptr<int32_t>(), torch_parallel_for());
    });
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
  const auto go = grad_out.contiguous(), fin = final_t.contiguous(), nc = n_contrib.contiguous();
  const core::SplatGrid grid{batch_size, height, width, alpha_min, alpha_max, /*t_min=*/0.0};  // unused
  AT_DISPATCH_FLOATING_TYPES(features.scalar_type(), "bev_gaussian_splat_bwd_cpu", [&] {
    std::vector<at::Tensor> keep;
    const auto in = splat_inputs<scalar_t>(means2d, cov2d, opacities, features, means3d, batch_idx, &keep);
    call_core([&] {
      core::splat_backward<scalar_t>(in, grid, go.data_ptr<scalar_t>(), fin.data_ptr<scalar_t>(),
                                     nc.data_ptr<int32_t>(), grad_means2d.data_ptr<scalar_t>(),
                                     grad_cov2d.data_ptr<scalar_t>(), grad_opacities.data_ptr<scalar_t>(),
                                     grad_features.data_ptr<scalar_t>(), torch_parallel_for());
    });
  });
  return {grad_means2d, grad_cov2d, grad_opacities, grad_features};
}

}  // namespace

TORCH_LIBRARY_IMPL(rgd3d_plugin, CPU, m) {
  m.impl("_bev_gaussian_splat_fwd", &splat_fwd_cpu);
  m.impl("_bev_gaussian_splat_bwd", &splat_bwd_cpu);
}

}  // namespace rgd3d_plugin
