// PyTorch-frontend conversions of the torch custom ops (pytorch_conversions.h). A torch.export'ed graph names a
// custom op by its overload, `rgd3d_plugin.<op>.default`; a TorchScript graph by `rgd3d_plugin::<op>`. Both are
// registered. The scalar arguments arrive as Constant inputs (the PyTorch frontend makes a Python float an f32
// constant and an int an i32 or i64 one), read here into the ops' attributes.
#include "pytorch_conversions.h"

#include <openvino/frontend/extension/conversion.hpp>
#include <openvino/frontend/node_context.hpp>
#include <openvino/op/constant.hpp>

#include <memory>
#include <string>

#include "bev_gaussian_splat_op.h"
#include "circle_nms_op.h"
#include "radius_neighbors_op.h"

namespace rgd3d_plugin {
namespace openvino {
namespace {

using ov::frontend::NodeContext;

void check_input_count(const NodeContext& context, const char* op, size_t count) {
  OPENVINO_ASSERT(context.get_input_size() == count, "rgd3d_plugin::", op, " takes ", count, " arguments, got ",
                  context.get_input_size());
}

// The value of scalar argument `index` (`name`), which must be a constant of the graph.
template <typename T>
T constant_argument(const NodeContext& context, size_t index, const char* op, const char* name) {
  const auto constant = ov::as_type_ptr<ov::op::v0::Constant>(context.get_input(static_cast<int>(index))
                                                                  .get_node_shared_ptr());
  OPENVINO_ASSERT(constant != nullptr, "rgd3d_plugin::", op, ": argument ", name, " must be a constant of the "
                  "graph (a Python number at export time) to become an attribute of the OpenVINO op");
  const auto values = constant->cast_vector<T>();
  OPENVINO_ASSERT(values.size() == 1, "rgd3d_plugin::", op, ": argument ", name, " must be a scalar, got ",
                  values.size(), " values");
  return values[0];
}

ov::OutputVector convert_splat_forward(const NodeContext& context) {
  constexpr const char* op = "_bev_gaussian_splat_fwd";
  check_input_count(context, op, 12);
  ov::OutputVector tensors;
  for (int i = 0; i < 6; ++i) tensors.push_back(context.get_input(i));
  const auto node = std::make_shared<BevGaussianSplat>(
      tensors, constant_argument<int64_t>(context, 6, op, "batch_size"),
      constant_argument<int64_t>(context, 7, op, "height"), constant_argument<int64_t>(context, 8, op, "width"),
      constant_argument<double>(context, 9, op, "alpha_min"), constant_argument<double>(context, 10, op, "alpha_max"),
      constant_argument<double>(context, 11, op, "t_min"));
  return node->outputs();
}

ov::OutputVector convert_radius_neighbors(const NodeContext& context) {
  constexpr const char* op = "radius_neighbors";
  check_input_count(context, op, 3);
  const auto node = std::make_shared<RadiusNeighbors>(context.get_input(0), context.get_input(1),
                                                      constant_argument<double>(context, 2, op, "radius"));
  return node->outputs();
}

ov::OutputVector convert_circle_nms(const NodeContext& context) {
  constexpr const char* op = "circle_nms";
  check_input_count(context, op, 4);
  const auto node = std::make_shared<CircleNms>(context.get_input(0), context.get_input(1),
                                                constant_argument<double>(context, 2, op, "dist_thresh"),
                                                constant_argument<int64_t>(context, 3, op, "post_max_size"));
  return node->outputs();
}

}  // namespace

std::vector<ov::Extension::Ptr> pytorch_conversions() {
  const std::pair<const char*, ov::frontend::CreatorFunction> converters[] = {
      {"_bev_gaussian_splat_fwd", convert_splat_forward},
      {"radius_neighbors", convert_radius_neighbors},
      {"circle_nms", convert_circle_nms},
  };
  std::vector<ov::Extension::Ptr> extensions;
  for (const auto& [name, converter] : converters) {
    for (const std::string& type : {"rgd3d_plugin." + std::string(name) + ".default", "rgd3d_plugin::" +
                                    std::string(name)}) {
      extensions.push_back(std::make_shared<ov::frontend::ConversionExtension>(type, converter));
    }
  }
  return extensions;
}

}  // namespace openvino
}  // namespace rgd3d_plugin
