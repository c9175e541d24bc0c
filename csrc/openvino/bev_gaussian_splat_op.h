// OpenVINO op `rgd3d_plugin::BevGaussianSplat`: the forward of the torch op rgd3d_plugin::_bev_gaussian_splat_fwd,
// evaluated by the same torch-free CPU core (csrc/ops/cpu/core/bev_gaussian_splat_core.h).
//
// Inputs: means2d [N, 2], cov2d [N, 3], opacities [N], features [N, C], means3d [N, 3] (all f32 or all f64),
// batch_idx [N] (i64 or i32). N may be dynamic (and 0). Attributes: batch_size, height, width (>= 1), alpha_min,
// alpha_max, t_min. Outputs: out [B, C, H, W] and final_t [B, H, W] in the features' type, n_contrib [B, H, W] i32.
#pragma once

#include <openvino/op/op.hpp>

#include <cstdint>
#include <memory>

namespace rgd3d_plugin {
namespace openvino {

class BevGaussianSplat : public ov::op::Op {
 public:
  OPENVINO_OP("BevGaussianSplat", "rgd3d_plugin");

  BevGaussianSplat() = default;
  BevGaussianSplat(const ov::OutputVector& inputs, int64_t batch_size, int64_t height, int64_t width,
                   double alpha_min, double alpha_max, double t_min);

  void validate_and_infer_types() override;
  std::shared_ptr<ov::Node> clone_with_new_inputs(const ov::OutputVector& new_inputs) const override;
  bool visit_attributes(ov::AttributeVisitor& visitor) override;
  bool evaluate(ov::TensorVector& outputs, const ov::TensorVector& inputs) const override;
  bool has_evaluate() const override { return true; }

 private:
  int64_t batch_size_ = 1;
  int64_t height_ = 1;
  int64_t width_ = 1;
  double alpha_min_ = 0.0;
  double alpha_max_ = 1.0;
  double t_min_ = 0.0;
};

}  // namespace openvino
}  // namespace rgd3d_plugin
