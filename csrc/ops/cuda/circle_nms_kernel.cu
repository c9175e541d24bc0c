// CUDA kernel of `circle_nms`: one block per row walks the candidates in index order; for each one still
// standing, the block's threads remove the later candidates within the threshold in parallel. The same
// greedy answer as the CPU backend, with the distances of csrc/ops/circle_nms_math.h.
#include <cuda_runtime.h>

#include <cstdint>

#include "ops/circle_nms_math.h"
#include "ops/cuda/circle_nms_kernel.cuh"

namespace rgd3d_plugin {
namespace nms {
namespace {

constexpr int kThreads = 256;

template <typename scalar_t>
__global__ void circle_nms_kernel(int64_t k, const scalar_t* __restrict__ centers, const bool* __restrict__ valid,
                                  scalar_t thresh, int64_t post_max_size, bool* remaining, bool* __restrict__ keep) {
  const int64_t row = blockIdx.x;
  centers += row * k * 2;
  valid += row * k;
  remaining += row * k;
  keep += row * k;
  for (int64_t j = threadIdx.x; j < k; j += blockDim.x) remaining[j] = valid[j];
  // Every thread reads the same remaining[i] after each barrier, so each counts the kept ones itself and
  // all of them leave the loop together.
  int64_t kept = 0;
  for (int64_t i = 0; i < k && kept < post_max_size; ++i) {
    __syncthreads();  // the previous round's removals are visible to every thread
    if (!remaining[i]) continue;
    const scalar_t x = centers[2 * i], y = centers[2 * i + 1];
    for (int64_t j = i + 1 + threadIdx.x; j < k; j += blockDim.x) {
      if (squared_distance(centers[2 * j] - x, centers[2 * j + 1] - y) <= thresh) remaining[j] = false;
    }
    if (threadIdx.x == 0) keep[i] = true;
    ++kept;
  }
}

}  // namespace

template <typename scalar_t>
cudaError_t launch_circle_nms(int64_t b, int64_t k, const scalar_t* centers, const bool* valid, scalar_t thresh,
                              int64_t post_max_size, bool* remaining, bool* keep, cudaStream_t stream) {
  circle_nms_kernel<scalar_t><<<static_cast<unsigned int>(b), kThreads, 0, stream>>>(
      k, centers, valid, thresh, post_max_size, remaining, keep);
  return cudaGetLastError();
}

template cudaError_t launch_circle_nms<float>(int64_t, int64_t, const float*, const bool*, float, int64_t, bool*,
                                              bool*, cudaStream_t);
template cudaError_t launch_circle_nms<double>(int64_t, int64_t, const double*, const bool*, double, int64_t, bool*,
                                               bool*, cudaStream_t);

}  // namespace nms
}  // namespace rgd3d_plugin
