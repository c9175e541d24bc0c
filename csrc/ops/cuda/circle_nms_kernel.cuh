// CUDA launcher of `circle_nms` (float32 and float64): one block per row. CUDA headers only: the torch binding
// (circle_nms_cuda.cpp) allocates the buffers and checks the returned error.
#pragma once

#include <cuda_runtime.h>

#include <cstdint>

namespace rgd3d_plugin {
namespace nms {

// keep[b, i] = whether candidate i of row b is kept; `remaining` is [B, K] scratch; keep must start false.
template <typename scalar_t>
cudaError_t launch_circle_nms(int64_t b, int64_t k, const scalar_t* centers, const bool* valid, scalar_t thresh,
                              int64_t post_max_size, bool* remaining, bool* keep, cudaStream_t stream);

}  // namespace nms
}  // namespace rgd3d_plugin
