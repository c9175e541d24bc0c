// OpenVINO adapter of the CPU radius_neighbors core (radius_neighbors_op.h): plan (count), set the output shapes,
// fill.
#include "radius_neighbors_op.h"

#include <cmath>
#include <vector>

#include "ops/cpu/core/radius_neighbors_core.h"
#include "parallel.h"
#include "tensor_args.h"

namespace rgd3d_plugin {
namespace openvino {
namespace {

template <typename T>
void neighbors(const ov::TensorVector& inputs, double radius, ov::TensorVector& outputs) {
  std::vector<int64_t> batch_storage;
  const int64_t* batch_idx = int64_data(inputs[1], &batch_storage);
  const int64_t n = static_cast<int64_t>(inputs[0].get_shape()[0]);
  call_core([&] {
    const core::RadiusNeighborsPlan<T> plan(static_cast<const T*>(inputs[0].data()), batch_idx, n, radius,
                                            thread_parallel_for());
    const size_t total = static_cast<size_t>(plan.total());
    outputs[0].set_shape({total});
    outputs[1].set_shape({total});
    plan.fill(static_cast<int64_t*>(outputs[0].data()), static_cast<int64_t*>(outputs[1].data()),
              thread_parallel_for());
  });
}

}  // namespace

RadiusNeighbors::RadiusNeighbors(const ov::Output<ov::Node>& xyz, const ov::Output<ov::Node>& batch_idx,
                                 double radius)
    : Op({xyz, batch_idx}), radius_(radius) {
  constructor_validate_and_infer_types();
}

void RadiusNeighbors::validate_and_infer_types() {
  NODE_VALIDATION_CHECK(this, get_input_size() == 2, "RadiusNeighbors takes 2 inputs (xyz, batch_idx), got ",
                        get_input_size());
  NODE_VALIDATION_CHECK(this, std::isfinite(radius_) && radius_ > 0,
                        "RadiusNeighbors: radius must be finite and > 0, got ", radius_);
  const ov::element::Type type = get_input_element_type(0), index_type = get_input_element_type(1);
  NODE_VALIDATION_CHECK(this, type.is_dynamic() || type == ov::element::f32 || type == ov::element::f64,
                        "RadiusNeighbors: xyz must be f32 or f64, got ", type);
  NODE_VALIDATION_CHECK(this, index_type.is_dynamic() || index_type == ov::element::i64 ||
                        index_type == ov::element::i32, "RadiusNeighbors: batch_idx must be i64 or i32, got ",
                        index_type);
  const ov::PartialShape& xyz = get_input_partial_shape(0);
  const ov::PartialShape& batch = get_input_partial_shape(1);
  NODE_VALIDATION_CHECK(this, xyz.compatible(ov::PartialShape{ov::Dimension::dynamic(), 3}),
                        "RadiusNeighbors: xyz must have shape [N, 3], got ", xyz);
  NODE_VALIDATION_CHECK(this, batch.rank().compatible(1) &&
                        (xyz.rank().is_dynamic() || batch.rank().is_dynamic() || batch[0].compatible(xyz[0])),
                        "RadiusNeighbors: batch_idx must have shape [N] (N of xyz ", xyz, "), got ", batch);
  set_output_type(0, ov::element::i64, ov::PartialShape{ov::Dimension::dynamic()});
  set_output_type(1, ov::element::i64, ov::PartialShape{ov::Dimension::dynamic()});
}

std::shared_ptr<ov::Node> RadiusNeighbors::clone_with_new_inputs(const ov::OutputVector& new_inputs) const {
  OPENVINO_ASSERT(new_inputs.size() == 2, "RadiusNeighbors takes 2 inputs, got ", new_inputs.size());
  return std::make_shared<RadiusNeighbors>(new_inputs[0], new_inputs[1], radius_);
}

bool RadiusNeighbors::visit_attributes(ov::AttributeVisitor& visitor) {
  visitor.on_attribute("radius", radius_);
  return true;
}

bool RadiusNeighbors::evaluate(ov::TensorVector& outputs, const ov::TensorVector& inputs) const {
  const ov::Shape& xyz = inputs[0].get_shape();
  const ov::Shape& batch = inputs[1].get_shape();
  OPENVINO_ASSERT(xyz.size() == 2 && xyz[1] == 3, "RadiusNeighbors: xyz must have shape [N, 3], got ", xyz);
  OPENVINO_ASSERT(batch.size() == 1 && batch[0] == xyz[0], "RadiusNeighbors: batch_idx must have shape [N] = [",
                  xyz[0], "], got ", batch);
  const ov::element::Type type = inputs[0].get_element_type();
  if (type == ov::element::f32) {
    neighbors<float>(inputs, radius_, outputs);
  } else if (type == ov::element::f64) {
    neighbors<double>(inputs, radius_, outputs);
  } else {
    OPENVINO_THROW("RadiusNeighbors: xyz must be f32 or f64, got ", type);
  }
  return true;
}

}  // namespace openvino
}  // namespace rgd3d_plugin
