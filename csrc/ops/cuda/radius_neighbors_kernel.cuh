// CUDA launchers of `radius_neighbors` (float32 and float64), one thread per point in cell-sorted order. CUDA
// headers only: the torch binding (radius_neighbors_cuda.cpp) allocates the buffers and checks the returned errors.
// Stages: the binding's cell sort -> launch_count -> the binding's prefix sum (one host sync for the total) ->
// launch_fill -> the binding's final (center, neighbor) sort.
#pragma once

#include <cuda_runtime.h>

#include <cstdint>

#include "ops/radius_neighbors_math.h"

namespace rgd3d_plugin {
namespace radius {

// counts[i] = number of neighbours of point i (itself included).
template <typename scalar_t>
cudaError_t launch_count(int64_t n, const scalar_t* xyz, const int64_t* keys, const int64_t* sorted_keys,
                         const int64_t* order, Grid grid, int64_t* counts, cudaStream_t stream);

// Writes point i's neighbours (cell order) and i itself as their centre into [ends[i] - counts[i], ends[i]).
template <typename scalar_t>
cudaError_t launch_fill(int64_t n, const scalar_t* xyz, const int64_t* keys, const int64_t* sorted_keys,
                        const int64_t* order, Grid grid, const int64_t* counts, const int64_t* ends,
                        int64_t* center, int64_t* neighbor, cudaStream_t stream);

}  // namespace radius
}  // namespace rgd3d_plugin
