// Schemas of the BEV Gaussian splat rasteriser and the argument checks its kernels share (the grid's through the
// torch-free core, cpu/core/bev_gaussian_splat_core.h). Kernels: cpu/bev_gaussian_splat_kernel.cpp,
// cuda/bev_gaussian_splat_cuda.cpp (binding of cuda/bev_gaussian_splat_kernel.cu); fake kernels and autograd:
// rgd3d_plugin/ops/bev_gaussian_splat.py.
#include "ops/bev_gaussian_splat.h"

#include <torch/library.h>

#include <utility>
#include <vector>

#include "ops/cpu/core/bev_gaussian_splat_core.h"
#include "ops/torch_core_bridge.h"

namespace rgd3d_plugin {

namespace {
void check_vector(const at::Tensor& t, const char* name, int64_t n, int64_t width, const at::Tensor& ref) {
  if (width == 0) {
    TORCH_CHECK_VALUE(t.dim() == 1 && t.size(0) == n, "bev_gaussian_splat: ", name, " must have shape [", n,
                      "], got ", t.sizes());
  } else {
    TORCH_CHECK_VALUE(t.dim() == 2 && t.size(0) == n && t.size(1) == width, "bev_gaussian_splat: ", name,
                      " must have shape [", n, ", ", width, "], got ", t.sizes());
  }
  TORCH_CHECK_VALUE(t.device() == ref.device(), "bev_gaussian_splat: ", name, " is on ", t.device(),
                    ", features on ", ref.device());
}
}  // namespace

void check_splat_args(const at::Tensor& means2d, const at::Tensor& cov2d, const at::Tensor& opacities,
                      const at::Tensor& features, const at::Tensor& means3d, const at::Tensor& batch_idx,
                      int64_t batch_size, int64_t height, int64_t width) {
  TORCH_CHECK_VALUE(features.dim() == 2 && features.size(1) >= 1, "bev_gaussian_splat: features must have shape "
                    "[N, C] with C >= 1, got ", features.sizes());
  TORCH_CHECK_TYPE(features.scalar_type() == at::kFloat || features.scalar_type() == at::kDouble,
                   "bev_gaussian_splat: features must be float32 or float64, got ", features.scalar_type());
  const int64_t n = features.size(0);
  check_vector(means2d, "means2d", n, 2, features);
  check_vector(cov2d, "cov2d", n, 3, features);
  check_vector(opacities, "opacities", n, 0, features);
  check_vector(means3d, "means3d", n, 3, features);
  check_vector(batch_idx, "batch_idx", n, 0, features);
  for (const auto& [t, name] : {std::pair<const at::Tensor&, const char*>{means2d, "means2d"}, {cov2d, "cov2d"},
                                {opacities, "opacities"}, {means3d, "means3d"}}) {
    TORCH_CHECK_TYPE(t.scalar_type() == features.scalar_type(), "bev_gaussian_splat: ", name, " has dtype ",
                     t.scalar_type(), ", features ", features.scalar_type());
  }
  TORCH_CHECK_TYPE(batch_idx.scalar_type() == at::kLong, "bev_gaussian_splat: batch_idx must be int64, got ",
                   batch_idx.scalar_type());
  call_core([&] { core::check_splat_grid(batch_size, height, width); });
}

void check_splat_bwd_args(const at::Tensor& grad_out, const at::Tensor& features, const at::Tensor& final_t,
                          const at::Tensor& n_contrib, int64_t batch_size, int64_t height, int64_t width) {
  const std::vector<int64_t> out_vec{batch_size, features.size(1), height, width};
  const std::vector<int64_t> pix_vec{batch_size, height, width};
  const at::IntArrayRef out_shape(out_vec), pix_shape(pix_vec);
  // One message per tensor for shape, dtype and device alike: a TypeError only when the dtype alone is wrong.
  const auto check = [&](const at::Tensor& t, const char* name, at::ScalarType dtype, at::IntArrayRef shape) {
    TORCH_CHECK_VALUE(t.sizes() == shape && t.device() == features.device(), "bev_gaussian_splat: ", name,
                      " must be ", dtype, " ", shape, " on ", features.device(), ", got ", t.scalar_type(), " ",
                      t.sizes(), " on ", t.device());
    TORCH_CHECK_TYPE(t.scalar_type() == dtype, "bev_gaussian_splat: ", name, " must be ", dtype, " ", shape,
                     " on ", features.device(), ", got ", t.scalar_type(), " ", t.sizes(), " on ", t.device());
  };
  check(grad_out, "grad_out", features.scalar_type(), out_shape);
  check(final_t, "final_t", features.scalar_type(), pix_shape);
  check(n_contrib, "n_contrib", at::kInt, pix_shape);
}

TORCH_LIBRARY_FRAGMENT(rgd3d_plugin, m) {
  // Rasterises N 2D Gaussians (pixel units) into out [B, C, H, W] (contiguous). means3d [N, 3] only sets the
  // compositing order: z descending, then x ascending, then y ascending (ref §12; docs/ops.md). Also returns, per
  // pixel, the final transmittance final_t [B, H, W] and n_contrib [B, H, W] (int32: how far down its tile's
  // sorted list the last added Gaussian sits), which the backward needs. A batch_idx outside [0, B) raises.
  m.def(
      "_bev_gaussian_splat_fwd(Tensor means2d, Tensor cov2d, Tensor opacities, Tensor features, Tensor means3d, "
      "Tensor batch_idx, int batch_size, SymInt height, SymInt width, float alpha_min, float alpha_max, "
      "float t_min) -> (Tensor out, Tensor final_t, Tensor n_contrib)");
  // Gradients of out with respect to means2d [N, 2], cov2d [N, 3], opacities [N] and features [N, C].
  m.def(
      "_bev_gaussian_splat_bwd(Tensor grad_out, Tensor means2d, Tensor cov2d, Tensor opacities, Tensor features, "
      "Tensor means3d, Tensor batch_idx, Tensor final_t, Tensor n_contrib, int batch_size, SymInt height, "
      "SymInt width, float alpha_min, float alpha_max) -> (Tensor grad_means2d, Tensor grad_cov2d, "
      "Tensor grad_opacities, Tensor grad_features)");
}

}  // namespace rgd3d_plugin
