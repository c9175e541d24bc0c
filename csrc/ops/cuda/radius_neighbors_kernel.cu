// CUDA kernels of `radius_neighbors`: one thread per point, in cell-sorted order, for the count pass and the
// fill pass of csrc/ops/radius_neighbors_math.h. CUDA headers only (compiles with plain nvcc); the torch
// binding, the cell sort and the final per-centre ordering are in radius_neighbors_cuda.cpp.
#include <cuda_runtime.h>

#include <cstdint>

#include "ops/cuda/radius_neighbors_kernel.cuh"
#include "ops/radius_neighbors_math.h"

namespace rgd3d_plugin {
namespace radius {
namespace {

constexpr int kThreads = 256;

template <typename scalar_t>
__global__ void count_kernel(int64_t n, const scalar_t* __restrict__ xyz, const int64_t* __restrict__ keys,
                             const int64_t* __restrict__ sorted_keys, const int64_t* __restrict__ order, Grid grid,
                             int64_t* __restrict__ counts) {
  const int64_t k = static_cast<int64_t>(blockIdx.x) * blockDim.x + threadIdx.x;
  if (k >= n) return;
  const int64_t i = order[k];  // sorted order: neighbouring threads search the same cells
  CountSink sink;
  SortedLocator locate{sorted_keys, n};
  scan_neighbors(i, n, xyz, keys, sorted_keys, order, grid, locate, sink);
  counts[i] = sink.count;
}

template <typename scalar_t>
__global__ void fill_kernel(int64_t n, const scalar_t* __restrict__ xyz, const int64_t* __restrict__ keys,
                            const int64_t* __restrict__ sorted_keys, const int64_t* __restrict__ order, Grid grid,
                            const int64_t* __restrict__ counts, const int64_t* __restrict__ ends,
                            int64_t* __restrict__ center, int64_t* __restrict__ neighbor) {
  const int64_t k = static_cast<int64_t>(blockIdx.x) * blockDim.x + threadIdx.x;
  if (k >= n) return;
  const int64_t i = order[k];
  const int64_t start = ends[i] - counts[i];
  FillSink sink{neighbor + start};
  SortedLocator locate{sorted_keys, n};
  scan_neighbors(i, n, xyz, keys, sorted_keys, order, grid, locate, sink);
  for (int64_t c = start; c < ends[i]; ++c) center[c] = i;
}

inline unsigned int blocks_for(int64_t n) { return static_cast<unsigned int>((n + kThreads - 1) / kThreads); }

}  // namespace

template <typename scalar_t>
cudaError_t launch_count(int64_t n, const scalar_t* xyz, const int64_t* keys, const int64_t* sorted_keys,
                         const int64_t* order, Grid grid, int64_t* counts, cudaStream_t stream) {
  count_kernel<scalar_t><<<blocks_for(n), kThreads, 0, stream>>>(n, xyz, keys, sorted_keys, order, grid, counts);
  return cudaGetLastError();
}

template <typename scalar_t>
cudaError_t launch_fill(int64_t n, const scalar_t* xyz, const int64_t* keys, const int64_t* sorted_keys,
                        const int64_t* order, Grid grid, const int64_t* counts, const int64_t* ends,
                        int64_t* center, int64_t* neighbor, cudaStream_t stream) {
  fill_kernel<scalar_t><<<blocks_for(n), kThreads, 0, stream>>>(n, xyz, keys, sorted_keys, order, grid, counts,
                                                                ends, center, neighbor);
  return cudaGetLastError();
}

template cudaError_t launch_count<float>(int64_t, const float*, const int64_t*, const int64_t*, const int64_t*,
                                         Grid, int64_t*, cudaStream_t);
template cudaError_t launch_count<double>(int64_t, const double*, const int64_t*, const int64_t*, const int64_t*,
                                          Grid, int64_t*, cudaStream_t);
template cudaError_t launch_fill<float>(int64_t, const float*, const int64_t*, const int64_t*, const int64_t*,
                                        Grid, const int64_t*, const int64_t*, int64_t*, int64_t*, cudaStream_t);
template cudaError_t launch_fill<double>(int64_t, const double*, const int64_t*, const int64_t*, const int64_t*,
                                         Grid, const int64_t*, const int64_t*, int64_t*, int64_t*, cudaStream_t);

}  // namespace radius
}  // namespace rgd3d_plugin
