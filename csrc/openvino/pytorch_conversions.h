// The PyTorch-frontend mapping of the torch custom ops onto the OpenVINO ops: one ConversionExtension per op
// name as the frontend sees it, reading the scalar arguments (constants in the graph) into the ops' attributes.
#pragma once

#include <openvino/core/extension.hpp>

#include <vector>

namespace rgd3d_plugin {
namespace openvino {

// The conversion extensions of _bev_gaussian_splat_fwd, radius_neighbors and circle_nms.
std::vector<ov::Extension::Ptr> pytorch_conversions();

}  // namespace openvino
}  // namespace rgd3d_plugin
