// OpenVINO adapter of the CPU circle_nms core (circle_nms_op.h).
#include "circle_nms_op.h"

#include "ops/cpu/core/circle_nms_core.h"
#include "parallel.h"
#include "tensor_args.h"

namespace rgd3d_plugin {
namespace openvino {
namespace {

bool is_mask_type(const ov::element::Type& type) {
  return type == ov::element::boolean || type == ov::element::u8;  // both one byte, 0 or 1
}

}  // namespace

CircleNms::CircleNms(const ov::Output<ov::Node>& centers, const ov::Output<ov::Node>& valid, double dist_thresh,
                     int64_t post_max_size)
    : Op({centers, valid}), dist_thresh_(dist_thresh), post_max_size_(post_max_size) {
  constructor_validate_and_infer_types();
}

void CircleNms::validate_and_infer_types() {
  NODE_VALIDATION_CHECK(this, get_input_size() == 2, "CircleNms takes 2 inputs (centers, valid), got ",
                        get_input_size());
  NODE_VALIDATION_CHECK(this, post_max_size_ >= 0, "CircleNms: post_max_size must be >= 0, got ", post_max_size_);
  const ov::element::Type type = get_input_element_type(0), mask_type = get_input_element_type(1);
  NODE_VALIDATION_CHECK(this, type.is_dynamic() || type == ov::element::f32 || type == ov::element::f64,
                        "CircleNms: centers must be f32 or f64, got ", type);
  NODE_VALIDATION_CHECK(this, mask_type.is_dynamic() || is_mask_type(mask_type),
                        "CircleNms: valid must be boolean, got ", mask_type);
  const ov::PartialShape& centers = get_input_partial_shape(0);
  const ov::PartialShape& valid = get_input_partial_shape(1);
  NODE_VALIDATION_CHECK(this, centers.compatible(ov::PartialShape{ov::Dimension::dynamic(),
                                                                  ov::Dimension::dynamic(), 2}),
                        "CircleNms: centers must have shape [B, K, 2], got ", centers);
  ov::PartialShape keep = ov::PartialShape::dynamic(2);
  if (centers.rank().is_static()) keep = ov::PartialShape{centers[0], centers[1]};
  NODE_VALIDATION_CHECK(this, ov::PartialShape::merge_into(keep, valid),
                        "CircleNms: valid must have shape [B, K] (B, K of centers ", centers, "), got ", valid);
  set_output_type(0, ov::element::boolean, keep);
}

std::shared_ptr<ov::Node> CircleNms::clone_with_new_inputs(const ov::OutputVector& new_inputs) const {
  OPENVINO_ASSERT(new_inputs.size() == 2, "CircleNms takes 2 inputs, got ", new_inputs.size());
  return std::make_shared<CircleNms>(new_inputs[0], new_inputs[1], dist_thresh_, post_max_size_);
}

bool CircleNms::visit_attributes(ov::AttributeVisitor& visitor) {
  visitor.on_attribute("dist_thresh", dist_thresh_);
  visitor.on_attribute("post_max_size", post_max_size_);
  return true;
}

bool CircleNms::evaluate(ov::TensorVector& outputs, const ov::TensorVector& inputs) const {
  const ov::Shape& centers = inputs[0].get_shape();
  const ov::Shape& valid = inputs[1].get_shape();
  OPENVINO_ASSERT(centers.size() == 3 && centers[2] == 2, "CircleNms: centers must have shape [B, K, 2], got ",
                  centers);
  OPENVINO_ASSERT(valid == ov::Shape({centers[0], centers[1]}), "CircleNms: valid must have shape [B, K] = [",
                  centers[0], ", ", centers[1], "], got ", valid);
  OPENVINO_ASSERT(is_mask_type(inputs[1].get_element_type()), "CircleNms: valid must be boolean, got ",
                  inputs[1].get_element_type());
  outputs[0].set_shape(valid);
  const int64_t b = static_cast<int64_t>(centers[0]), k = static_cast<int64_t>(centers[1]);
  const auto* mask = static_cast<const bool*>(inputs[1].data());
  auto* keep = static_cast<bool*>(outputs[0].data());
  const ov::element::Type type = inputs[0].get_element_type();
  call_core([&] {
    if (type == ov::element::f32) {
      core::circle_nms<float>(static_cast<const float*>(inputs[0].data()), mask, b, k, dist_thresh_, post_max_size_,
                              keep, thread_parallel_for());
    } else if (type == ov::element::f64) {
      core::circle_nms<double>(static_cast<const double*>(inputs[0].data()), mask, b, k, dist_thresh_,
                               post_max_size_, keep, thread_parallel_for());
    } else {
      OPENVINO_THROW("CircleNms: centers must be f32 or f64, got ", type);
    }
  });
  return true;
}

}  // namespace openvino
}  // namespace rgd3d_plugin
