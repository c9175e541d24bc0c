// Argument checks shared by the CPU kernel and the CUDA binding of the BEV Gaussian splat (ATen, host only).
// Defined in bev_gaussian_splat.cpp.
#pragma once

#include <ATen/core/Tensor.h>

namespace rgd3d_plugin {

// Checks the shapes and devices (TORCH_CHECK_VALUE) and dtypes (TORCH_CHECK_TYPE) of the rasteriser's inputs,
// naming the offending argument.
void check_splat_args(const at::Tensor& means2d, const at::Tensor& cov2d, const at::Tensor& opacities,
                      const at::Tensor& features, const at::Tensor& means3d, const at::Tensor& batch_idx,
                      int64_t batch_size, int64_t height, int64_t width);

// The same for the backward's extra inputs.
void check_splat_bwd_args(const at::Tensor& grad_out, const at::Tensor& features, const at::Tensor& final_t,
                          const at::Tensor& n_contrib, int64_t batch_size, int64_t height, int64_t width);

}  // namespace rgd3d_plugin
