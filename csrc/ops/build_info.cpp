// Reports which backends this library was compiled with, against which torch and CUDA, and which CPU
// instruction-set variants it holds; and which variant the CPU kernels use now.
#include <torch/library.h>
#include <torch/version.h>

#include <string>

#if defined(WITH_CUDA)
#include <cuda.h>  // CUDA_VERSION
#endif

#include "ops/cpu/core/cpu_capability.h"
#include "ops/torch_core_bridge.h"

namespace rgd3d_plugin {
namespace {

std::string build_info() {
  std::string info = "torch=" TORCH_VERSION ";cpu=1;cpu_capabilities=" + compiled_cpu_capabilities();
#if defined(WITH_CUDA)
  info += ";cuda=1;cuda_version=" + std::to_string(CUDA_VERSION);
#else
  info += ";cuda=0";
#endif
  return info;
}

std::string current_cpu_capability() {
  return call_core([] { return std::string(cpu_capability_name(cpu_capability())); });
}

}  // namespace

TORCH_LIBRARY_FRAGMENT(rgd3d_plugin, m) {
  // key=value pairs separated by ';', fixed for the library.
  m.def("_build_info() -> str", &build_info);
  // "default" or "avx2": the CPU kernels' variant for the next call (it follows RGD3D_CPU_CAPABILITY).
  m.def("_cpu_capability() -> str", &current_cpu_capability);
}

}  // namespace rgd3d_plugin
