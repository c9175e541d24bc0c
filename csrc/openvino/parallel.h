// The OpenVINO ops' parallel-for for the torch-free cores: plain std::thread, one contiguous chunk per thread.
#pragma once

#include "ops/cpu/core/parallel.h"

namespace rgd3d_plugin {
namespace openvino {

// Splits [begin, end) into at most hardware_concurrency chunks of at least `grain` indices, runs them on
// threads of their own (the first on the caller's), joins them and re-throws the first exception.
const core::ParallelFor& thread_parallel_for();

}  // namespace openvino
}  // namespace rgd3d_plugin
