// What the torch ops hand the torch-free CPU cores (csrc/ops/cpu/core/): at::parallel_for as their parallel-for,
// and a wrapper that re-raises a core::ValueError as TORCH_CHECK_VALUE (a Python ValueError, same message).
#pragma once

#include <ATen/Parallel.h>
#include <c10/util/Exception.h>

#include <utility>

#include "ops/cpu/core/errors.h"
#include "ops/cpu/core/parallel.h"

namespace rgd3d_plugin {

// at::parallel_for (ATen's thread pool or OpenMP, its intra-op thread count) for the cores.
inline const core::ParallelFor& torch_parallel_for() {
  static const core::ParallelFor parallel_for = [](int64_t begin, int64_t end, int64_t grain,
                                                   const core::ParallelBody& body) {
    at::parallel_for(begin, end, grain, [&](int64_t lo, int64_t hi) { body(lo, hi); });
  };
  return parallel_for;
}

// Runs fn(), a call into the core, turning its ValueError into the torch op's ValueError.
template <typename Fn>
decltype(auto) call_core(Fn&& fn) {
  try {
    return std::forward<Fn>(fn)();
  } catch (const core::ValueError& error) {
    TORCH_CHECK_VALUE(false, error.what());
  }
}

}  // namespace rgd3d_plugin
