// How a torch-free core runs a loop in parallel: the adapter passes in its framework's parallel-for
// (csrc/ops/torch_core_bridge.h: at::parallel_for; csrc/openvino/parallel.h: std::thread). The cores' results
// never depend on how a range is split into chunks.
#pragma once

#include <cstdint>
#include <functional>

namespace rgd3d_plugin {
namespace core {

// body(lo, hi) handles the indices [lo, hi); each index is handled exactly once.
using ParallelBody = std::function<void(int64_t lo, int64_t hi)>;

// Calls body on chunks that cover [begin, end), each at least `grain` long (but the last), possibly at once
// on several threads; returns when all are done, re-throwing the first exception a chunk threw.
using ParallelFor = std::function<void(int64_t begin, int64_t end, int64_t grain, const ParallelBody& body)>;

}  // namespace core
}  // namespace rgd3d_plugin
