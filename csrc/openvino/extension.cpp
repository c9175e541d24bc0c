// The OpenVINO extension library librgd3d_openvino_ops.so: the three ops (for reading and compiling models) and
// their PyTorch-frontend conversions (for openvino.convert_model(..., extension=[library])).
#include <openvino/core/extension.hpp>
#include <openvino/core/op_extension.hpp>

#include <vector>

#include "bev_gaussian_splat_op.h"
#include "circle_nms_op.h"
#include "pytorch_conversions.h"
#include "radius_neighbors_op.h"

namespace {

std::vector<ov::Extension::Ptr> all_extensions() {
  using namespace rgd3d_plugin::openvino;
  std::vector<ov::Extension::Ptr> extensions{std::make_shared<ov::OpExtension<BevGaussianSplat>>(),
                                             std::make_shared<ov::OpExtension<RadiusNeighbors>>(),
                                             std::make_shared<ov::OpExtension<CircleNms>>()};
  for (auto& conversion : pytorch_conversions()) extensions.push_back(conversion);
  return extensions;
}

}  // namespace

OPENVINO_CREATE_EXTENSIONS(all_extensions());
