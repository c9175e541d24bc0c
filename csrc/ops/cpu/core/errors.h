// The one error type of the torch-free CPU cores: a bad argument or input value. Its message is the whole text
// the user sees; each adapter re-raises it in its framework's way (csrc/ops/torch_core_bridge.h: a Python
// ValueError; csrc/openvino/: OPENVINO_THROW).
#pragma once

#include <sstream>
#include <stdexcept>
#include <string>

namespace rgd3d_plugin {
namespace core {

class ValueError : public std::invalid_argument {
 public:
  explicit ValueError(const std::string& message) : std::invalid_argument(message) {}
};

// The parts written one after another with operator<<, as c10::str does, so that a message built here reads
// exactly as the TORCH_CHECK_VALUE it replaces.
template <typename... Parts>
std::string message(const Parts&... parts) {
  std::ostringstream out;
  (out << ... << parts);
  return out.str();
}

// Throws ValueError(message(parts...)) unless `condition` holds.
template <typename... Parts>
void check(bool condition, const Parts&... parts) {
  if (!condition) throw ValueError(message(parts...));
}

}  // namespace core
}  // namespace rgd3d_plugin
