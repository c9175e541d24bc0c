// CPU backend of `circle_nms`: the torch adapter of the torch-free core (core/circle_nms_core.h).
#include <ATen/Dispatch.h>
#include <ATen/core/Tensor.h>
#include <ATen/ops/empty.h>
#include <torch/library.h>

#include "ops/circle_nms.h"
#include "ops/cpu/core/circle_nms_core.h"
#include "ops/torch_core_bridge.h"

namespace rgd3d_plugin {
namespace {

at::Tensor circle_nms_cpu(const at::Tensor& centers, const at::Tensor& valid, double dist_thresh,
                          int64_t post_max_size) {
  TORCH_CHECK_VALUE(centers.device().is_cpu(), "circle_nms (CPU): centers must be a CPU tensor");
  nms::check_inputs(centers, valid, post_max_size);
  const int64_t b = centers.size(0), k = centers.size(1);
  at::Tensor keep = at::empty({b, k}, valid.options());
  const at::Tensor c = centers.contiguous();
  const at::Tensor v = valid.contiguous();
  AT_DISPATCH_FLOATING_TYPES(c.scalar_type(), "circle_nms_cpu", [&] {
    call_core([&] {
      core::circle_nms<scalar_t>(c.data_ptr<scalar_t>(), v.data_ptr<bool>(), b, k, dist_thresh, post_max_size,
                                 keep.data_ptr<bool>(), torch_parallel_for());
    });
  });
  return keep;
}

}  // namespace

TORCH_LIBRARY_IMPL(rgd3d_plugin, CPU, m) { m.impl("circle_nms", &circle_nms_cpu); }

}  // namespace rgd3d_plugin
