// CUDA launchers of the BEV Gaussian splat rasteriser (float32), tile-binned like 3DGS. CUDA headers only: the
// torch binding (bev_gaussian_splat_cuda.cpp) allocates the buffers and checks the returned errors (every
// function returns the first failing CUDA call's error, launches included).
// Stages: prepare_geometry (per Gaussian) -> the caller reads the summary (one host sync) ->
// bin_instances (sort by (batch, tile, rank in compositing order)) -> render_forward / render_backward.
#pragma once

#include <cuda_runtime.h>

#include <cstddef>
#include <cstdint>

namespace rgd3d_plugin {
namespace splat_cuda {

// Bytes of the per-Gaussian workspace for n Gaussians.
cudaError_t geometry_bytes(int64_t n, size_t* bytes);
// Bytes of the per-instance workspace.
cudaError_t binning_bytes(int64_t instances, int64_t num_tiles, size_t* bytes);

// Conic, support square, tiles touched and rank in compositing order (ref §12: z descending, then x ascending,
// then y ascending of means3d [N, 3]; equal positions in input order) of each Gaussian, into `geometry`. Writes
// the device int64 summary[2]: the number of (tile, Gaussian) instances, and the smallest i whose batch_idx is
// outside [0, batch_size) or -1; the caller raises for the latter (such a Gaussian touches no tile). Gaussians
// with a non-positive-definite covariance are culled.
cudaError_t prepare_geometry(const float* means2d, const float* cov2d, const float* opacities, const float* means3d,
                             const int64_t* batch_idx, int64_t n, int64_t batch_size, int height, int width,
                             void* geometry, int64_t* summary, cudaStream_t stream);

// Keys (batch * tiles + tile) << 32 | rank for every instance, radix-sorted, and each tile's range.
cudaError_t bin_instances(const int64_t* batch_idx, int64_t n, int64_t batch_size, int height, int width,
                          const void* geometry, int64_t instances, void* binning, cudaStream_t stream);

// out [B, C, H, W], final_t [B, H, W], n_contrib [B, H, W] (position in the tile's list after the last
// added Gaussian). Channels are processed in register chunks, so any C works.
cudaError_t render_forward(const void* geometry, const void* binning, int64_t n, int64_t instances,
                           const float* features, int64_t channels, int64_t batch_size, int height, int width,
                           float alpha_min, float alpha_max, float t_min, float* out, float* final_t,
                           int32_t* n_contrib, cudaStream_t stream);

// Accumulates (atomically, hence not bit-deterministic) into zero-initialised grad_means2d [N, 2],
// grad_opacities [N], grad_features [N, C] and grad_conic [N, 3], then converts grad_conic into
// grad_cov2d [N, 3].
cudaError_t render_backward(const void* geometry, const void* binning, int64_t n, int64_t instances,
                            const float* cov2d, const float* features, const float* grad_out, const float* final_t,
                            const int32_t* n_contrib, int64_t channels, int64_t batch_size, int height, int width,
                            float alpha_min, float alpha_max, float* grad_means2d, float* grad_conic,
                            float* grad_cov2d, float* grad_opacities, float* grad_features, cudaStream_t stream);

}  // namespace splat_cuda
}  // namespace rgd3d_plugin
