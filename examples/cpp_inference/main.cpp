// Runs an exported RadarGaussianDet3D package (tools/export.py) on one radar frame and prints its boxes.
//
//   rgd3d_detect OP_LIBRARY PACKAGE POINTS.bin
//
// OP_LIBRARY is rgd3d_plugin/_C.so: loading it registers the compiled ops (splat, radius neighbours) that
// the package calls. PACKAGE holds two models: "preprocess" (the config's test pipeline on the raw point
// columns) and "model" (points -> boxes, scores, labels). POINTS.bin holds float32 rows of the package's
// point columns (metadata rgd3d.point_dim), as the dataset's .bin files. Output: one line per box,
//   box <label> <class> <score> <x> <y> <z_bottom> <dx> <dy> <dz> <yaw>
// in the radar frame, with 9 significant digits (float32 values round-trip).
#include <dlfcn.h>

#include <cstdio>
#include <fstream>
#include <iostream>
#include <stdexcept>
#include <string>
#include <unordered_map>
#include <vector>

// The tensor class and the one operator used, not <ATen/ATen.h> (every operator): a fraction of its compile time.
#include <ATen/core/Tensor.h>
#include <ATen/ops/empty.h>
#include <torch/csrc/inductor/aoti_package/model_package_loader.h>

namespace {

// The package's class names, stored as a JSON list of plain strings: ["Car", "Pedestrian", "Cyclist"].
std::vector<std::string> parse_class_names(const std::string& json) {
  std::vector<std::string> names;
  size_t pos = 0;
  while ((pos = json.find('"', pos)) != std::string::npos) {
    const size_t end = json.find('"', pos + 1);
    if (end == std::string::npos) throw std::runtime_error("malformed rgd3d.class_names: " + json);
    names.push_back(json.substr(pos + 1, end - pos - 1));
    pos = end + 1;
  }
  return names;
}

std::string metadata_value(const std::unordered_map<std::string, std::string>& metadata, const std::string& key,
                           const std::string& package) {
  const auto it = metadata.find(key);
  if (it == metadata.end()) throw std::runtime_error(package + ": no " + key + " metadata (not a tools/export.py package)");
  return it->second;
}

// Reads float32 rows of `dim` columns; the size must be a multiple of a row.
at::Tensor read_points(const std::string& path, int64_t dim) {
  std::ifstream file(path, std::ios::binary | std::ios::ate);
  if (!file) throw std::runtime_error("point file not found: " + path);
  const std::streamsize size = file.tellg();
  const std::streamsize row = 4 * static_cast<std::streamsize>(dim);
  if (size % row != 0) {
    throw std::runtime_error(path + ": " + std::to_string(size) + " bytes is not a multiple of " + std::to_string(row) +
                             " bytes (" + std::to_string(dim) + " float32 columns per point)");
  }
  at::Tensor points = at::empty({size / row, dim}, at::kFloat);
  file.seekg(0);
  file.read(reinterpret_cast<char*>(points.data_ptr<float>()), size);
  return points;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 4) {
    std::cerr << "usage: " << argv[0] << " OP_LIBRARY PACKAGE POINTS.bin\n";
    return 2;
  }
  const std::string op_library = argv[1], package = argv[2], points_path = argv[3];
  try {
    // RTLD_LAZY: the library's Python module entry point (PyInit__C) is never called, so libpython is not needed.
    if (dlopen(op_library.c_str(), RTLD_LAZY | RTLD_GLOBAL) == nullptr) {
      throw std::runtime_error("cannot load the op library " + op_library + ": " + dlerror());
    }
    torch::inductor::AOTIModelPackageLoader preprocess(package, "preprocess");
    torch::inductor::AOTIModelPackageLoader detector(package, "model");
    const auto metadata = detector.get_metadata();
    const int64_t point_dim = std::stoll(metadata_value(metadata, "rgd3d.point_dim", package));
    const auto class_names = parse_class_names(metadata_value(metadata, "rgd3d.class_names", package));

    at::Tensor points = read_points(points_path, point_dim);
    std::vector<at::Tensor> boxes_scores_labels;
    if (points.size(0) > 0) {
      at::Tensor frame = preprocess.run({points})[0];
      if (frame.size(0) > 0) boxes_scores_labels = detector.run({frame});
    }
    const int64_t count = boxes_scores_labels.empty() ? 0 : boxes_scores_labels[0].size(0);
    std::printf("points %lld boxes %lld\n", static_cast<long long>(points.size(0)), static_cast<long long>(count));
    for (int64_t k = 0; k < count; ++k) {
      const auto box = boxes_scores_labels[0][k].contiguous();
      const float* b = box.data_ptr<float>();
      const int64_t label = boxes_scores_labels[2][k].item<int64_t>();
      const std::string name = label >= 0 && label < static_cast<int64_t>(class_names.size()) ? class_names[label] : "?";
      std::printf("box %lld %s %.9g %.9g %.9g %.9g %.9g %.9g %.9g %.9g\n", static_cast<long long>(label), name.c_str(),
                  boxes_scores_labels[1][k].item<float>(), b[0], b[1], b[2], b[3], b[4], b[5], b[6]);
    }
  } catch (const std::exception& err) {
    std::cerr << "error: " << err.what() << "\n";
    return 1;
  }
  return 0;
}
