// CPU backend of `radius_neighbors`: the torch adapter of the torch-free core (core/radius_neighbors_core.h):
// the plan counts the pairs, which sizes the outputs, then fills them.
#include <ATen/Dispatch.h>
#include <ATen/core/Tensor.h>
#include <ATen/ops/empty.h>
#include <torch/library.h>

#include <tuple>

#include "ops/cpu/core/radius_neighbors_core.h"
#include "ops/radius_neighbors.h"
#include "ops/torch_core_bridge.h"

namespace rgd3d_plugin {
namespace {

std::tuple<at::Tensor, at::Tensor> radius_neighbors_cpu(const at::Tensor& xyz, const at::Tensor& batch_idx,
                                                        double radius) {
  TORCH_CHECK_VALUE(xyz.device().is_cpu(), "radius_neighbors (CPU): xyz must be a CPU tensor");
  radius::check_inputs(xyz, batch_idx);
  const auto long_opts = xyz.options().dtype(at::kLong);
  const at::Tensor points = xyz.contiguous(), batch = batch_idx.contiguous();
  at::Tensor center, neighbor;
  AT_DISPATCH_FLOATING_TYPES(points.scalar_type(), "radius_neighbors_cpu", [&] {
    call_core([&] {
      const core::RadiusNeighborsPlan<scalar_t> plan(points.data_ptr<scalar_t>(), batch.data_ptr<int64_t>(),
                                                     points.size(0), radius, torch_parallel_for());
      center = at::empty({plan.total()}, long_opts);
      neighbor = at::empty({plan.total()}, long_opts);
      plan.fill(center.data_ptr<int64_t>(), neighbor.data_ptr<int64_t>(), torch_parallel_for());
    });
  });
  return {center, neighbor};
}

}  // namespace

TORCH_LIBRARY_IMPL(rgd3d_plugin, CPU, m) { m.impl("radius_neighbors", &radius_neighbors_cpu); }

}  // namespace rgd3d_plugin
