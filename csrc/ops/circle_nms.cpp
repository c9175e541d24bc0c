// Schema of `circle_nms` and the input checks its kernels share (post_max_size's through the torch-free core,
// cpu/core/circle_nms_core.h). Kernels: cpu/circle_nms_kernel.cpp, cuda/circle_nms_cuda.cpp (binding of
// cuda/circle_nms_kernel.cu); fake kernel: rgd3d_plugin/ops/circle_nms.py.
#include "ops/circle_nms.h"

#include <torch/library.h>

#include "ops/cpu/core/circle_nms_core.h"
#include "ops/torch_core_bridge.h"

namespace rgd3d_plugin {
namespace nms {

void check_inputs(const at::Tensor& centers, const at::Tensor& valid, int64_t post_max_size) {
  TORCH_CHECK_VALUE(centers.dim() == 3 && centers.size(2) == 2, "circle_nms: centers must have shape [B, K, 2], got ",
                    centers.sizes());
  TORCH_CHECK_TYPE(centers.scalar_type() == at::kFloat || centers.scalar_type() == at::kDouble,
                   "circle_nms: centers must be float32 or float64, got ", centers.scalar_type());
  TORCH_CHECK_VALUE(valid.dim() == 2 && valid.size(0) == centers.size(0) && valid.size(1) == centers.size(1),
                    "circle_nms: valid must have shape [B, K] = [", centers.size(0), ", ", centers.size(1), "], got ",
                    valid.sizes());
  TORCH_CHECK_TYPE(valid.scalar_type() == at::kBool, "circle_nms: valid must be bool, got ", valid.scalar_type());
  TORCH_CHECK_VALUE(valid.device() == centers.device(), "circle_nms: valid is on ", valid.device(),
                    " but centers is on ", centers.device());
  call_core([&] { core::check_circle_nms_args(post_max_size); });
}

}  // namespace nms

TORCH_LIBRARY_FRAGMENT(rgd3d_plugin, m) {
  // Greedy circle NMS of score-sorted candidates: [B, K] bool mask of the kept ones (at most post_max_size per row).
  m.def("circle_nms(Tensor centers, Tensor valid, float dist_thresh, int post_max_size) -> Tensor");
}

}  // namespace rgd3d_plugin
