// Thin torch binding of the CUDA `circle_nms`: checks, buffers, and the kernel of circle_nms_kernel.cu on the
// current stream.
#include <ATen/Dispatch.h>
#include <ATen/core/Tensor.h>
#include <ATen/ops/empty.h>
#include <ATen/ops/zeros.h>
#include <c10/cuda/CUDAGuard.h>
#include <c10/cuda/CUDAStream.h>
#include <torch/library.h>

#include "ops/circle_nms.h"
#include "ops/cuda/circle_nms_kernel.cuh"

namespace rgd3d_plugin {
namespace nms {
namespace {

at::Tensor circle_nms_cuda(const at::Tensor& centers, const at::Tensor& valid, double dist_thresh,
                           int64_t post_max_size) {
  TORCH_CHECK_VALUE(centers.is_cuda(), "circle_nms (CUDA): centers must be a CUDA tensor");
  check_inputs(centers, valid, post_max_size);
  const c10::cuda::CUDAGuard guard(centers.device());
  const int64_t b = centers.size(0), k = centers.size(1);
  at::Tensor keep = at::zeros({b, k}, valid.options());
  if (b == 0 || k == 0) return keep;
  TORCH_CHECK_VALUE(b <= 0x7fffffff, "circle_nms (CUDA): at most 2^31 - 1 rows, got ", b);
  const at::Tensor c = centers.contiguous();
  const at::Tensor v = valid.contiguous();
  at::Tensor remaining = at::empty({b, k}, valid.options());
  const cudaStream_t stream = c10::cuda::getCurrentCUDAStream().stream();
  AT_DISPATCH_FLOATING_TYPES(c.scalar_type(), "circle_nms_cuda", [&] {
    const cudaError_t err = launch_circle_nms<scalar_t>(b, k, c.data_ptr<scalar_t>(), v.data_ptr<bool>(),
                                                        static_cast<scalar_t>(dist_thresh), post_max_size,
                                                        remaining.data_ptr<bool>(), keep.data_ptr<bool>(), stream);
    TORCH_CHECK(err == cudaSuccess, "circle_nms (CUDA): kernel failed: ", cudaGetErrorString(err));
  });
  return keep;
}

}  // namespace

TORCH_LIBRARY_IMPL(rgd3d_plugin, CUDA, m) { m.impl("circle_nms", &circle_nms_cuda); }

}  // namespace nms
}  // namespace rgd3d_plugin
