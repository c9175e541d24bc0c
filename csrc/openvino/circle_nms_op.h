// OpenVINO op `rgd3d_plugin::CircleNms`: the torch op rgd3d_plugin::circle_nms, evaluated by the same torch-free
// CPU core (csrc/ops/cpu/core/circle_nms_core.h).
//
// Inputs: centers [B, K, 2] (f32 or f64, each row sorted by descending score), valid [B, K] (boolean, or u8 0/1).
// Attributes: dist_thresh (squared distance), post_max_size (>= 0). Output: keep [B, K] boolean.
#pragma once

#include <openvino/op/op.hpp>

#include <cstdint>
#include <memory>

namespace rgd3d_plugin {
namespace openvino {

class CircleNms : public ov::op::Op {
 public:
  OPENVINO_OP("CircleNms", "rgd3d_plugin");

  CircleNms() = default;
  CircleNms(const ov::Output<ov::Node>& centers, const ov::Output<ov::Node>& valid, double dist_thresh,
            int64_t post_max_size);

  void validate_and_infer_types() override;
  std::shared_ptr<ov::Node> clone_with_new_inputs(const ov::OutputVector& new_inputs) const override;
  bool visit_attributes(ov::AttributeVisitor& visitor) override;
  bool evaluate(ov::TensorVector& outputs, const ov::TensorVector& inputs) const override;
  bool has_evaluate() const override { return true; }

 private:
  double dist_thresh_ = 0.0;
  int64_t post_max_size_ = 0;
};

}  // namespace openvino
}  // namespace rgd3d_plugin
