// Which CPU instruction-set variant of the per-capability kernels (csrc/ops/cpu/capability/, compiled once per
// capability by setup.py and csrc/openvino/CMakeLists.txt) runs. Both define RGD3D_HAVE_CPU_AVX2 when they
// compiled the AVX2 variant. Torch-free.
#pragma once

#include <string>

namespace rgd3d_plugin {

enum class CpuCapability { kDefault, kAvx2 };

// "default" or "avx2".
const char* cpu_capability_name(CpuCapability capability);

// The compiled variants, comma-separated: "default" or "default,avx2".
std::string compiled_cpu_capabilities();

// The variant in use: the best compiled one that this CPU supports, capped by the environment variable
// RGD3D_CPU_CAPABILITY ("default" or "avx2") when it is set. Read on every call, so a test can switch it.
// Throws core::ValueError for any other value of the variable.
CpuCapability cpu_capability();

}  // namespace rgd3d_plugin
