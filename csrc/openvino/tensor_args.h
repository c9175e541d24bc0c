// What the OpenVINO ops' evaluate() share: the core's errors as OpenVINO exceptions, and the index inputs as
// int64 whatever their integer type (OpenVINO's CPU plugin may lower int64 to int32 inside a compiled model).
#pragma once

#include <openvino/core/except.hpp>
#include <openvino/runtime/tensor.hpp>

#include <cstdint>
#include <utility>
#include <vector>

#include "ops/cpu/core/errors.h"

namespace rgd3d_plugin {
namespace openvino {

// Runs fn(), a call into the core, turning its ValueError into an ov::Exception with the same message.
template <typename Fn>
void call_core(Fn&& fn) {
  try {
    std::forward<Fn>(fn)();
  } catch (const core::ValueError& error) {
    OPENVINO_THROW(error.what());
  }
}

// The values of an integer tensor (i32 or i64) as int64. `storage` keeps a widened copy when one is needed.
inline const int64_t* int64_data(const ov::Tensor& tensor, std::vector<int64_t>* storage) {
  if (tensor.get_element_type() == ov::element::i64) return static_cast<const int64_t*>(tensor.data());
  OPENVINO_ASSERT(tensor.get_element_type() == ov::element::i32, "expected an i32 or i64 tensor, got ",
                  tensor.get_element_type());
  const auto* values = static_cast<const int32_t*>(tensor.data());
  storage->assign(values, values + tensor.get_size());
  return storage->data();
}

}  // namespace openvino
}  // namespace rgd3d_plugin
