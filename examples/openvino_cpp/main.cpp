// Runs an exported OpenVINO folder of RadarGaussianDet3D (tools/export.py --backend openvino) on one radar frame
// and prints its boxes. No torch: the OpenVINO runtime and the folder's extension library only.
//
//   rgd3d_ov_detect MODEL_DIR POINTS.bin
//
// MODEL_DIR holds rgd3d_model.json (the manifest), preprocess.xml (the config's test pipeline on the raw point
// columns), detector.xml (points -> boxes, scores, labels) and the library of the compiled ops as OpenVINO
// extension ops. POINTS.bin holds float32 rows of the model's point columns (the manifest's point_dim), as the
// dataset's .bin files. Output: one line per box,
//   box <label> <class> <score> <x> <y> <z_bottom> <dx> <dy> <dz> <yaw>
// in the radar frame, with 9 significant digits (float32 values round-trip).
#include <algorithm>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include <openvino/openvino.hpp>

namespace {

std::string read_text(const std::string& path) {
  std::ifstream file(path);
  if (!file) throw std::runtime_error(path + " not found (not an exported OpenVINO folder of tools/export.py)");
  std::stringstream text;
  text << file.rdbuf();
  return text.str();
}

// The text after `"key":` in the manifest (a flat JSON object written by tools/export.py).
size_t value_start(const std::string& json, const std::string& key) {
  const size_t at = json.find("\"" + key + "\":");
  if (at == std::string::npos) throw std::runtime_error("rgd3d_model.json has no " + key);
  return json.find_first_not_of(" \n\t", at + key.size() + 3);
}

std::string string_value(const std::string& json, const std::string& key) {
  const size_t start = value_start(json, key);
  const size_t end = json.find('"', start + 1);
  if (json[start] != '"' || end == std::string::npos) throw std::runtime_error("rgd3d_model.json: bad " + key);
  return json.substr(start + 1, end - start - 1);
}

// A list of plain strings, e.g. "class_names": ["Car", "Pedestrian", "Cyclist"].
std::vector<std::string> string_list(const std::string& json, const std::string& key) {
  size_t pos = value_start(json, key);
  const size_t end = json.find(']', pos);
  if (json[pos] != '[' || end == std::string::npos) throw std::runtime_error("rgd3d_model.json: bad " + key);
  std::vector<std::string> items;
  while ((pos = json.find('"', pos)) != std::string::npos && pos < end) {
    const size_t close = json.find('"', pos + 1);
    items.push_back(json.substr(pos + 1, close - pos - 1));
    pos = close + 1;
  }
  return items;
}

// Reads float32 rows of `dim` columns; the size must be a multiple of a row.
std::vector<float> read_points(const std::string& path, size_t dim) {
  std::ifstream file(path, std::ios::binary | std::ios::ate);
  if (!file) throw std::runtime_error("point file not found: " + path);
  const std::streamsize size = file.tellg();
  const std::streamsize row = 4 * static_cast<std::streamsize>(dim);
  if (size % row != 0) {
    throw std::runtime_error(path + ": " + std::to_string(size) + " bytes is not a multiple of " + std::to_string(row) +
                             " bytes (" + std::to_string(dim) + " float32 columns per point)");
  }
  std::vector<float> points(static_cast<size_t>(size / 4));
  file.seekg(0);
  file.read(reinterpret_cast<char*>(points.data()), size);
  return points;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 3) {
    std::cerr << "usage: " << argv[0] << " MODEL_DIR POINTS.bin\n";
    return 2;
  }
  const std::string folder = argv[1], points_path = argv[2];
  try {
    const std::string manifest = read_text(folder + "/rgd3d_model.json");
    const size_t point_dim = std::stoul(manifest.substr(value_start(manifest, "point_dim")));
    const auto class_names = string_list(manifest, "class_names");
    ov::Core core;
    core.add_extension(folder + "/" + string_value(manifest, "ops_library"));
    // As the Python loader: bf16 only where the export asked for it and the CPU has it.
    const auto capabilities = core.get_property("CPU", ov::device::capabilities);
    const bool bf16 = string_value(manifest, "precision") == "bf16" &&
                      std::find(capabilities.begin(), capabilities.end(), "BF16") != capabilities.end();
    const auto precision = ov::hint::inference_precision(bf16 ? ov::element::bf16 : ov::element::f32);
    const auto latency = ov::hint::performance_mode(ov::hint::PerformanceMode::LATENCY);
    ov::InferRequest preprocess =
        core.compile_model(folder + "/preprocess.xml", "CPU", ov::hint::inference_precision(ov::element::f32), latency)
            .create_infer_request();
    ov::InferRequest detector = core.compile_model(folder + "/detector.xml", "CPU", precision, latency)
                                    .create_infer_request();

    std::vector<float> points = read_points(points_path, point_dim);
    const size_t num_points = points.size() / point_dim;
    size_t count = 0;
    ov::Tensor boxes, scores, labels;
    if (num_points > 0) {
      preprocess.set_input_tensor(ov::Tensor(ov::element::f32, {num_points, point_dim}, points.data()));
      preprocess.infer();
      const ov::Tensor frame = preprocess.get_output_tensor(0);
      if (frame.get_shape()[0] > 0) {
        detector.set_input_tensor(frame);
        detector.infer();
        boxes = detector.get_output_tensor(0);
        scores = detector.get_output_tensor(1);
        labels = detector.get_output_tensor(2);
        count = boxes.get_shape()[0];
      }
    }
    std::printf("points %zu boxes %zu\n", num_points, count);
    for (size_t k = 0; k < count; ++k) {
      const float* b = boxes.data<const float>() + 7 * k;
      const long long label = labels.get_element_type() == ov::element::i64 ? labels.data<const int64_t>()[k]
                                                                             : labels.data<const int32_t>()[k];
      const std::string name = label >= 0 && label < static_cast<long long>(class_names.size()) ? class_names[label] : "?";
      std::printf("box %lld %s %.9g %.9g %.9g %.9g %.9g %.9g %.9g %.9g\n", label, name.c_str(),
                  scores.data<const float>()[k], b[0], b[1], b[2], b[3], b[4], b[5], b[6]);
    }
  } catch (const std::exception& err) {
    std::cerr << "error: " << err.what() << "\n";
    return 1;
  }
  return 0;
}
