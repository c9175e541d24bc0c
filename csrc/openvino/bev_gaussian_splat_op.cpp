// OpenVINO adapter of the CPU splat core (bev_gaussian_splat_op.h).
#include "bev_gaussian_splat_op.h"

#include <vector>

#include "ops/cpu/core/bev_gaussian_splat_core.h"
#include "parallel.h"
#include "tensor_args.h"

namespace rgd3d_plugin {
namespace openvino {
namespace {

constexpr const char* kInputNames[] = {"means2d", "cov2d", "opacities", "features", "means3d", "batch_idx"};
constexpr int64_t kInputWidths[] = {2, 3, 0, -1, 3, 0};  // 0: a vector [N]; -1: any width (C)

template <typename T>
void forward(const ov::TensorVector& inputs, const core::SplatGrid& grid, ov::TensorVector& outputs) {
  std::vector<int64_t> batch_storage;
  const ov::Shape& features_shape = inputs[3].get_shape();
  const core::SplatInputs<T> in{static_cast<const T*>(inputs[0].data()), static_cast<const T*>(inputs[1].data()),
                                static_cast<const T*>(inputs[2].data()), static_cast<const T*>(inputs[3].data()),
                                static_cast<const T*>(inputs[4].data()), int64_data(inputs[5], &batch_storage),
                                static_cast<int64_t>(features_shape[0]), static_cast<int64_t>(features_shape[1])};
  call_core([&] {
    core::splat_forward<T>(in, grid, static_cast<T*>(outputs[0].data()), static_cast<T*>(outputs[1].data()),
                           static_cast<int32_t*>(outputs[2].data()), thread_parallel_for());
  });
}

}  // namespace

BevGaussianSplat::BevGaussianSplat(const ov::OutputVector& inputs, int64_t batch_size, int64_t height, int64_t width,
                                   double alpha_min, double alpha_max, double t_min)
    : Op(inputs),
      batch_size_(batch_size),
      height_(height),
      width_(width),
      alpha_min_(alpha_min),
      alpha_max_(alpha_max),
      t_min_(t_min) {
  constructor_validate_and_infer_types();
}

void BevGaussianSplat::validate_and_infer_types() {
  NODE_VALIDATION_CHECK(this, get_input_size() == 6, "BevGaussianSplat takes 6 inputs (means2d, cov2d, opacities, "
                        "features, means3d, batch_idx), got ", get_input_size());
  NODE_VALIDATION_CHECK(this, batch_size_ >= 1, "BevGaussianSplat: batch_size must be >= 1, got ", batch_size_);
  NODE_VALIDATION_CHECK(this, height_ >= 1 && width_ >= 1, "BevGaussianSplat: height and width must be >= 1, got ",
                        height_, "x", width_);
  const ov::element::Type type = get_input_element_type(3);
  NODE_VALIDATION_CHECK(this, type.is_dynamic() || type == ov::element::f32 || type == ov::element::f64,
                        "BevGaussianSplat: features must be f32 or f64, got ", type);
  ov::Dimension n = ov::Dimension::dynamic();
  for (size_t i = 0; i < 6; ++i) {
    const ov::PartialShape& shape = get_input_partial_shape(i);
    const int64_t width = kInputWidths[i];
    const ov::Rank rank(width == 0 ? 1 : 2);
    NODE_VALIDATION_CHECK(this, shape.rank().compatible(rank), "BevGaussianSplat: ", kInputNames[i], " must have ",
                          width == 0 ? "shape [N]" : width < 0 ? "shape [N, C]" : "shape [N, " +
                          std::to_string(width) + "]", ", got ", shape);
    if (shape.rank().is_dynamic()) continue;
    NODE_VALIDATION_CHECK(this, width <= 0 || shape[1].compatible(width), "BevGaussianSplat: ", kInputNames[i],
                          " must have shape [N, ", width, "], got ", shape);
    NODE_VALIDATION_CHECK(this, ov::Dimension::merge(n, n, shape[0]), "BevGaussianSplat: ", kInputNames[i],
                          " has ", shape[0], " rows, the inputs before it ", n);
    if (i == 5) {
      const ov::element::Type index_type = get_input_element_type(i);
      NODE_VALIDATION_CHECK(this, index_type.is_dynamic() || index_type == ov::element::i64 ||
                            index_type == ov::element::i32, "BevGaussianSplat: batch_idx must be i64 or i32, got ",
                            index_type);
    } else {
      NODE_VALIDATION_CHECK(this, get_input_element_type(i).compatible(type), "BevGaussianSplat: ", kInputNames[i],
                            " has type ", get_input_element_type(i), ", features ", type);
    }
  }
  const ov::PartialShape& features = get_input_partial_shape(3);
  const ov::Dimension channels = features.rank().is_static() ? features[1] : ov::Dimension::dynamic();
  NODE_VALIDATION_CHECK(this, channels.is_dynamic() || channels.get_length() >= 1,
                        "BevGaussianSplat: features must have shape [N, C] with C >= 1, got ", features);
  set_output_type(0, type, ov::PartialShape{batch_size_, channels, height_, width_});
  set_output_type(1, type, ov::PartialShape{batch_size_, height_, width_});
  set_output_type(2, ov::element::i32, ov::PartialShape{batch_size_, height_, width_});
}

std::shared_ptr<ov::Node> BevGaussianSplat::clone_with_new_inputs(const ov::OutputVector& new_inputs) const {
  return std::make_shared<BevGaussianSplat>(new_inputs, batch_size_, height_, width_, alpha_min_, alpha_max_,
                                            t_min_);
}

bool BevGaussianSplat::visit_attributes(ov::AttributeVisitor& visitor) {
  visitor.on_attribute("batch_size", batch_size_);
  visitor.on_attribute("height", height_);
  visitor.on_attribute("width", width_);
  visitor.on_attribute("alpha_min", alpha_min_);
  visitor.on_attribute("alpha_max", alpha_max_);
  visitor.on_attribute("t_min", t_min_);
  return true;
}

bool BevGaussianSplat::evaluate(ov::TensorVector& outputs, const ov::TensorVector& inputs) const {
  const ov::Shape& features = inputs[3].get_shape();
  OPENVINO_ASSERT(features.size() == 2, "BevGaussianSplat: features must have shape [N, C], got ", features);
  const size_t n = features[0];
  for (size_t i = 0; i < 6; ++i) {
    const ov::Shape& shape = inputs[i].get_shape();
    const int64_t width = kInputWidths[i];
    const bool ok = shape.size() == (width == 0 ? 1u : 2u) && shape[0] == n &&
                    (width <= 0 || shape[1] == static_cast<size_t>(width));
    OPENVINO_ASSERT(ok, "BevGaussianSplat: ", kInputNames[i], " has shape ", shape, ", features ", features);
  }
  const size_t b = batch_size_, h = height_, w = width_;
  outputs[0].set_shape({b, features[1], h, w});
  outputs[1].set_shape({b, h, w});
  outputs[2].set_shape({b, h, w});
  const core::SplatGrid grid{batch_size_, height_, width_, alpha_min_, alpha_max_, t_min_};
  const ov::element::Type type = inputs[3].get_element_type();
  if (type == ov::element::f32) {
    forward<float>(inputs, grid, outputs);
  } else if (type == ov::element::f64) {
    forward<double>(inputs, grid, outputs);
  } else {
    OPENVINO_THROW("BevGaussianSplat: features must be f32 or f64, got ", type);
  }
  return true;
}

}  // namespace openvino
}  // namespace rgd3d_plugin
