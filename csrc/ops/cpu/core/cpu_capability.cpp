// Run-time choice of the CPU kernels' instruction-set variant (cpu_capability.h).
#include "ops/cpu/core/cpu_capability.h"

#include <cstdlib>
#include <cstring>

#include "ops/cpu/core/errors.h"

namespace rgd3d_plugin {

const char* cpu_capability_name(CpuCapability capability) {
  return capability == CpuCapability::kAvx2 ? "avx2" : "default";
}

std::string compiled_cpu_capabilities() {
#if defined(RGD3D_HAVE_CPU_AVX2)
  return "default,avx2";
#else
  return "default";
#endif
}

CpuCapability cpu_capability() {
  const char* cap = std::getenv("RGD3D_CPU_CAPABILITY");
  const bool capped = cap != nullptr && cap[0] != '\0';
  core::check(!capped || std::strcmp(cap, "default") == 0 || std::strcmp(cap, "avx2") == 0,
              "the environment variable RGD3D_CPU_CAPABILITY must be 'default' or 'avx2', got '", cap, "'");
#if defined(RGD3D_HAVE_CPU_AVX2)
  // __builtin_cpu_supports also checks that the OS saves the AVX registers. Evaluated once.
  static const bool cpu_has_avx2 = __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma");
  if (cpu_has_avx2 && !(capped && std::strcmp(cap, "default") == 0)) return CpuCapability::kAvx2;
#endif
  return CpuCapability::kDefault;
}

}  // namespace rgd3d_plugin
