// OpenVINO op `rgd3d_plugin::RadiusNeighbors`: the torch op rgd3d_plugin::radius_neighbors, evaluated by the same
// torch-free CPU core (csrc/ops/cpu/core/radius_neighbors_core.h).
//
// Inputs: xyz [N, 3] (f32 or f64), batch_idx [N] (i64 or i32); N may be dynamic (and 0). Attribute: radius
// (finite, > 0). Outputs: center [P] and neighbor [P], i64, every pair of points of one frame closer than radius
// (each point its own neighbour) sorted by (center, neighbor); P depends on the data, so both are dynamic and
// evaluate() sets their shapes.
#pragma once

#include <openvino/op/op.hpp>

#include <memory>

namespace rgd3d_plugin {
namespace openvino {

class RadiusNeighbors : public ov::op::Op {
 public:
  OPENVINO_OP("RadiusNeighbors", "rgd3d_plugin");

  RadiusNeighbors() = default;
  RadiusNeighbors(const ov::Output<ov::Node>& xyz, const ov::Output<ov::Node>& batch_idx, double radius);

  void validate_and_infer_types() override;
  std::shared_ptr<ov::Node> clone_with_new_inputs(const ov::OutputVector& new_inputs) const override;
  bool visit_attributes(ov::AttributeVisitor& visitor) override;
  bool evaluate(ov::TensorVector& outputs, const ov::TensorVector& inputs) const override;
  bool has_evaluate() const override { return true; }

 private:
  double radius_ = 1.0;
};

}  // namespace openvino
}  // namespace rgd3d_plugin
