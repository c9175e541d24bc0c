// CUDA kernels of the BEV Gaussian splat: per-Gaussian preparation, CUB ranking in compositing order and
// (tile, rank) key sort, then one 16 x 16 thread block per tile compositing its pixels front to back from
// shared-memory batches. Plain nvcc: CUDA headers and the shared maths header only. Every CUDA call and launch is
// checked; its error goes back to the binding, which raises.
#include <cub/cub.cuh>

#include "ops/bev_gaussian_splat_math.h"
#include "ops/cuda/bev_gaussian_splat_kernel.cuh"

namespace rgd3d_plugin {
namespace splat_cuda {
namespace {

using splat::kTileSize;
using Splat = splat::Splat2D<float>;

constexpr int kBlock = kTileSize * kTileSize;  // one thread per pixel of a tile
constexpr int kChunk = 16;                     // feature channels held in registers per pass

// Returns the error of a CUDA runtime or CUB call, or of the launch just made (cudaGetLastError), to the caller.
#define RGD3D_CUDA_TRY(expr)                          \
  do {                                                \
    const cudaError_t rgd3d_err_ = (expr);            \
    if (rgd3d_err_ != cudaSuccess) return rgd3d_err_; \
  } while (0)

// Carves aligned buffers out of one workspace; with base == nullptr it only measures.
struct Carver {
  char* base;
  size_t offset = 0;
  template <typename T>
  T* take(size_t count) {
    offset = (offset + 255) / 256 * 256;
    T* p = base ? reinterpret_cast<T*>(base + offset) : nullptr;
    offset += count * sizeof(T);
    return p;
  }
};

struct Geometry {
  Splat* splats;
  int32_t* touched;
  int64_t* offsets;  // inclusive prefix sum of touched
  uint32_t* key_y;   // compositing order, pass 1: y ascending
  uint32_t* key_y_sorted;
  uint64_t* key_zx;  // pass 2 (stable, so y breaks its ties): z descending << 32 | x ascending
  uint64_t* key_zx_sorted;
  int32_t* order;         // 0 .. n - 1
  int32_t* order_y;       // after pass 1
  int32_t* order_sorted;  // after pass 2: the Gaussians in compositing order
  int32_t* rank;          // position of each Gaussian in that order
  unsigned long long* first_bad;  // smallest i with batch_idx[i] outside [0, B), or all ones
  void* temp;
  size_t temp_bytes;
  size_t bytes;  // the whole workspace
};

cudaError_t carve_geometry(void* base, int64_t n, Geometry* g) {
  Carver c{static_cast<char*>(base)};
  g->splats = c.take<Splat>(n);
  g->touched = c.take<int32_t>(n);
  g->offsets = c.take<int64_t>(n);
  g->key_y = c.take<uint32_t>(n);
  g->key_y_sorted = c.take<uint32_t>(n);
  g->key_zx = c.take<uint64_t>(n);
  g->key_zx_sorted = c.take<uint64_t>(n);
  g->order = c.take<int32_t>(n);
  g->order_y = c.take<int32_t>(n);
  g->order_sorted = c.take<int32_t>(n);
  g->rank = c.take<int32_t>(n);
  g->first_bad = c.take<unsigned long long>(1);
  size_t sort_y_bytes = 0, sort_zx_bytes = 0, scan_bytes = 0;
  RGD3D_CUDA_TRY(cub::DeviceRadixSort::SortPairs(nullptr, sort_y_bytes, g->key_y, g->key_y_sorted, g->order,
                                                 g->order_y, static_cast<int>(n)));
  RGD3D_CUDA_TRY(cub::DeviceRadixSort::SortPairs(nullptr, sort_zx_bytes, g->key_zx, g->key_zx_sorted, g->order_y,
                                                 g->order_sorted, static_cast<int>(n)));
  RGD3D_CUDA_TRY(cub::DeviceScan::InclusiveSum(nullptr, scan_bytes, g->touched, g->offsets, static_cast<int>(n)));
  g->temp_bytes = sort_y_bytes > sort_zx_bytes ? sort_y_bytes : sort_zx_bytes;
  g->temp_bytes = g->temp_bytes > scan_bytes ? g->temp_bytes : scan_bytes;
  g->temp = c.take<char>(g->temp_bytes);
  g->bytes = c.offset;
  return cudaSuccess;
}

struct Binning {
  uint64_t* keys;
  uint64_t* keys_sorted;
  int32_t* gauss;
  int32_t* gauss_sorted;
  int2* ranges;  // [num_tiles] (begin, end) into the sorted instances
  void* temp;
  size_t temp_bytes;
  size_t bytes;
};

cudaError_t carve_binning(void* base, int64_t instances, int64_t num_tiles, Binning* b) {
  Carver c{static_cast<char*>(base)};
  b->keys = c.take<uint64_t>(instances);
  b->keys_sorted = c.take<uint64_t>(instances);
  b->gauss = c.take<int32_t>(instances);
  b->gauss_sorted = c.take<int32_t>(instances);
  b->ranges = c.take<int2>(num_tiles);
  b->temp_bytes = 0;
  RGD3D_CUDA_TRY(cub::DeviceRadixSort::SortPairs(nullptr, b->temp_bytes, b->keys, b->keys_sorted, b->gauss,
                                                 b->gauss_sorted, static_cast<int>(instances)));
  b->temp = c.take<char>(b->temp_bytes);
  b->bytes = c.offset;
  return cudaSuccess;
}

int tiles_x_of(int width) { return (width + kTileSize - 1) / kTileSize; }
int tiles_y_of(int height) { return (height + kTileSize - 1) / kTileSize; }

int blocks_for(int64_t count, int threads) { return static_cast<int>((count + threads - 1) / threads); }

// Radix keys whose unsigned order is the CPU kernel's splat::composites_before (the same order as the comparison
// of the float values): the sign-magnitude bits mapped onto an unsigned order, -0 as +0, NaN last.
__device__ uint32_t ascending_key(float v) {
  if (v != v) return 0xffffffffu;
  const uint32_t bits = __float_as_uint(v == 0.f ? 0.f : v);
  return (bits & 0x80000000u) ? ~bits : (bits | 0x80000000u);
}

// Higher z first; NaN still last (after -inf, whose key is 0xff800000).
__device__ uint32_t descending_key(float z) { return z != z ? 0xffffffffu : ~ascending_key(z); }

__global__ void prepare_kernel(const float* means2d, const float* cov2d, const float* opacities, const float* means3d,
                               const int64_t* batch_idx, int64_t n, int64_t batch_size, int height, int width,
                               Geometry g) {
  const int64_t i = blockIdx.x * int64_t(blockDim.x) + threadIdx.x;
  if (i >= n) return;
  Splat& s = g.splats[i];
  const bool hit = splat::prepare_splat(means2d[2 * i], means2d[2 * i + 1], cov2d[3 * i], cov2d[3 * i + 1],
                                        cov2d[3 * i + 2], opacities[i], height, width, &s);
  const bool in_batch = batch_idx[i] >= 0 && batch_idx[i] < batch_size;
  if (!in_batch) atomicMin(g.first_bad, static_cast<unsigned long long>(i));  // the binding raises
  g.touched[i] = hit && in_batch ? (s.x1 / kTileSize - s.x0 / kTileSize + 1) * (s.y1 / kTileSize - s.y0 / kTileSize + 1)
                                 : 0;
  g.key_y[i] = ascending_key(means3d[3 * i + 1]);
  g.order[i] = static_cast<int32_t>(i);
}

__global__ void zx_key_kernel(const float* means3d, const int32_t* order_y, int64_t n, uint64_t* key_zx) {
  const int64_t j = blockIdx.x * int64_t(blockDim.x) + threadIdx.x;
  if (j >= n) return;
  const int64_t i = order_y[j];
  key_zx[j] = (uint64_t(descending_key(means3d[3 * i + 2])) << 32) | ascending_key(means3d[3 * i]);
}

__global__ void rank_kernel(const int32_t* order_sorted, int64_t n, int32_t* rank) {
  const int64_t j = blockIdx.x * int64_t(blockDim.x) + threadIdx.x;
  if (j < n) rank[order_sorted[j]] = static_cast<int32_t>(j);
}

__global__ void duplicate_kernel(const int64_t* batch_idx, int64_t n, int tiles_x, int tiles_per_item, Geometry g,
                                 Binning b) {
  const int64_t i = blockIdx.x * int64_t(blockDim.x) + threadIdx.x;
  if (i >= n || g.touched[i] == 0) return;
  const Splat s = g.splats[i];
  int64_t slot = g.offsets[i] - g.touched[i];
  const uint64_t base = uint64_t(batch_idx[i]) * tiles_per_item;
  for (int ty = s.y0 / kTileSize; ty <= s.y1 / kTileSize; ++ty) {
    for (int tx = s.x0 / kTileSize; tx <= s.x1 / kTileSize; ++tx) {
      b.keys[slot] = ((base + uint64_t(ty) * tiles_x + tx) << 32) | uint32_t(g.rank[i]);
      b.gauss[slot] = static_cast<int32_t>(i);
      ++slot;
    }
  }
}

__global__ void ranges_kernel(const uint64_t* keys_sorted, int64_t instances, int2* ranges) {
  const int64_t i = blockIdx.x * int64_t(blockDim.x) + threadIdx.x;
  if (i >= instances) return;
  const uint32_t tile = uint32_t(keys_sorted[i] >> 32);
  if (i == 0 || uint32_t(keys_sorted[i - 1] >> 32) != tile) ranges[tile].x = static_cast<int>(i);
  if (i == instances - 1 || uint32_t(keys_sorted[i + 1] >> 32) != tile) ranges[tile].y = static_cast<int>(i + 1);
}

struct TilePixel {
  int64_t b;
  int px, py;
  bool inside;
  int2 range;
};

__device__ TilePixel tile_pixel(const int2* ranges, int tiles_x, int tiles_y, int height, int width) {
  TilePixel t;
  t.b = blockIdx.z;
  t.px = blockIdx.x * kTileSize + threadIdx.x;
  t.py = blockIdx.y * kTileSize + threadIdx.y;
  t.inside = t.px < width && t.py < height;
  t.range = ranges[(t.b * tiles_y + blockIdx.y) * tiles_x + blockIdx.x];
  return t;
}

// One pass per chunk of kChunk channels; every pass walks the same list and sees the same alphas, and the
// first also writes final_t and n_contrib.
__global__ void __launch_bounds__(kBlock) forward_kernel(const Geometry g, const Binning b, const float* features,
                                                         int64_t channels, int tiles_x, int tiles_y, int height,
                                                         int width, float alpha_min, float alpha_max, float t_min,
                                                         float* out, float* final_t, int32_t* n_contrib) {
  __shared__ Splat batch[kBlock];
  __shared__ float batch_feat[kBlock][kChunk];
  const TilePixel tp = tile_pixel(b.ranges, tiles_x, tiles_y, height, width);
  const int thread = threadIdx.y * kTileSize + threadIdx.x;
  const int64_t plane = int64_t(height) * width;
  for (int64_t c0 = 0; c0 < channels; c0 += kChunk) {
    const int chunk = channels - c0 < kChunk ? static_cast<int>(channels - c0) : kChunk;
    float acc[kChunk];
#pragma unroll
    for (int c = 0; c < kChunk; ++c) acc[c] = 0.f;
    float trans = 1.f;
    int32_t last = 0;
    bool done = !tp.inside;
    for (int start = tp.range.x; start < tp.range.y; start += kBlock) {
      if (__syncthreads_count(!done) == 0) break;
      const int idx = start + thread;
      if (idx < tp.range.y) {
        const int32_t gid = b.gauss_sorted[idx];
        batch[thread] = g.splats[gid];
        for (int c = 0; c < chunk; ++c) batch_feat[thread][c] = features[gid * channels + c0 + c];
      }
      __syncthreads();
      const int count = min(kBlock, tp.range.y - start);
      for (int j = 0; j < count && !done; ++j) {
        const Splat& s = batch[j];
        if (!splat::in_support(tp.px, tp.py, s.x0, s.y0, s.x1, s.y1)) continue;
        float dx, dy, gval;
        const float alpha = splat::pixel_alpha(s, splat::gaussian_power(s, tp.px, tp.py, &dx, &dy), alpha_min,
                                               alpha_max, &gval);
        if (alpha == 0.f) continue;
        const float next = trans * (1.f - alpha);
        if (next < t_min) {
          done = true;
          continue;
        }
        const float w = alpha * trans;
#pragma unroll
        for (int c = 0; c < kChunk; ++c) acc[c] += w * batch_feat[j][c];
        trans = next;
        last = start + j - tp.range.x + 1;
      }
      __syncthreads();
    }
    if (tp.inside) {
      const int64_t pix = tp.py * int64_t(width) + tp.px;
      for (int c = 0; c < chunk; ++c) out[(tp.b * channels + c0 + c) * plane + pix] = acc[c];
      if (c0 == 0) {
        final_t[tp.b * plane + pix] = trans;
        n_contrib[tp.b * plane + pix] = last;
      }
    }
  }
}

__global__ void __launch_bounds__(kBlock) backward_kernel(const Geometry g, const Binning b, const float* features,
                                                          const float* grad_out, const float* final_t,
                                                          const int32_t* n_contrib, int64_t channels, int tiles_x,
                                                          int tiles_y, int height, int width, float alpha_min,
                                                          float alpha_max, float* grad_means2d, float* grad_conic,
                                                          float* grad_opacities, float* grad_features) {
  __shared__ Splat batch[kBlock];
  __shared__ int32_t batch_id[kBlock];
  __shared__ int deepest;
  const TilePixel tp = tile_pixel(b.ranges, tiles_x, tiles_y, height, width);
  const int thread = threadIdx.y * kTileSize + threadIdx.x;
  const int64_t plane = int64_t(height) * width;
  const int64_t pix = tp.py * int64_t(width) + tp.px;
  const int last = tp.inside ? n_contrib[tp.b * plane + pix] : 0;
  float trans = tp.inside ? final_t[tp.b * plane + pix] : 1.f;
  float after = 0.f;
  if (thread == 0) deepest = 0;
  __syncthreads();
  atomicMax(&deepest, last);
  __syncthreads();
  const float* gpix = grad_out + tp.b * channels * plane + pix;  // channel c at gpix[c * plane]
  // Back to front in batches: positions deepest - 1 down to 0 of the tile's list.
  for (int end = deepest; end > 0; end -= kBlock) {
    const int first = end - kBlock > 0 ? end - kBlock : 0;
    const int idx = first + thread;
    __syncthreads();
    if (idx < end) {
      const int32_t gid = b.gauss_sorted[tp.range.x + idx];
      batch[thread] = g.splats[gid];
      batch_id[thread] = gid;
    }
    __syncthreads();
    for (int k = end - 1; k >= first; --k) {
      if (k >= last) continue;
      const Splat& s = batch[k - first];
      if (!splat::in_support(tp.px, tp.py, s.x0, s.y0, s.x1, s.y1)) continue;
      float dx, dy, gval;
      const float alpha = splat::pixel_alpha(s, splat::gaussian_power(s, tp.px, tp.py, &dx, &dy), alpha_min,
                                             alpha_max, &gval);
      if (alpha == 0.f) continue;
      trans = trans / (1.f - alpha);
      const float w = alpha * trans;
      const int32_t gid = batch_id[k - first];
      const float* f = features + gid * channels;
      float* gf = grad_features + gid * channels;
      float fg = 0.f;
      for (int64_t c = 0; c < channels; ++c) {
        const float go = gpix[c * plane];
        fg += f[c] * go;
        atomicAdd(gf + c, w * go);
      }
      const float dalpha = trans * fg - after / (1.f - alpha);
      after += fg * w;
      float geo[6] = {0.f, 0.f, 0.f, 0.f, 0.f, 0.f};
      splat::alpha_backward(s, gval, dx, dy, alpha_max, dalpha, geo);
      atomicAdd(grad_means2d + 2 * gid, geo[0]);
      atomicAdd(grad_means2d + 2 * gid + 1, geo[1]);
      atomicAdd(grad_conic + 3 * gid, geo[2]);
      atomicAdd(grad_conic + 3 * gid + 1, geo[3]);
      atomicAdd(grad_conic + 3 * gid + 2, geo[4]);
      atomicAdd(grad_opacities + gid, geo[5]);
    }
  }
}

__global__ void conic_to_cov_kernel(const float* cov2d, const float* grad_conic, const int32_t* touched, int64_t n,
                                    float* grad_cov2d) {
  const int64_t i = blockIdx.x * int64_t(blockDim.x) + threadIdx.x;
  if (i >= n) return;
  if (touched[i] == 0) {  // culled, maybe singular
    grad_cov2d[3 * i] = grad_cov2d[3 * i + 1] = grad_cov2d[3 * i + 2] = 0.f;
    return;
  }
  splat::conic_backward(cov2d[3 * i], cov2d[3 * i + 1], cov2d[3 * i + 2], grad_conic[3 * i], grad_conic[3 * i + 1],
                        grad_conic[3 * i + 2], grad_cov2d + 3 * i, grad_cov2d + 3 * i + 1, grad_cov2d + 3 * i + 2);
}

// summary[0]: the number of (tile, Gaussian) instances; summary[1]: the first bad batch_idx position, or -1.
__global__ void summary_kernel(const int64_t* offsets, const unsigned long long* first_bad, int64_t n,
                               int64_t* summary) {
  summary[0] = n > 0 ? offsets[n - 1] : 0;
  summary[1] = *first_bad == ~0ull ? -1 : static_cast<int64_t>(*first_bad);
}

}  // namespace

cudaError_t geometry_bytes(int64_t n, size_t* bytes) {
  Geometry g;
  RGD3D_CUDA_TRY(carve_geometry(nullptr, n, &g));
  *bytes = g.bytes;
  return cudaSuccess;
}

cudaError_t binning_bytes(int64_t instances, int64_t num_tiles, size_t* bytes) {
  Binning b;
  RGD3D_CUDA_TRY(carve_binning(nullptr, instances, num_tiles, &b));
  *bytes = b.bytes;
  return cudaSuccess;
}

cudaError_t prepare_geometry(const float* means2d, const float* cov2d, const float* opacities, const float* means3d,
                             const int64_t* batch_idx, int64_t n, int64_t batch_size, int height, int width,
                             void* geometry, int64_t* summary, cudaStream_t stream) {
  Geometry g;
  RGD3D_CUDA_TRY(carve_geometry(geometry, n, &g));
  RGD3D_CUDA_TRY(cudaMemsetAsync(g.first_bad, 0xff, sizeof(*g.first_bad), stream));
  constexpr int kThreads = 256;
  if (n > 0) {
    prepare_kernel<<<blocks_for(n, kThreads), kThreads, 0, stream>>>(means2d, cov2d, opacities, means3d, batch_idx,
                                                                    n, batch_size, height, width, g);
    RGD3D_CUDA_TRY(cudaGetLastError());
    // The compositing order (ref §12) by two stable radix sorts, least significant key first: y ascending, then
    // (z descending, x ascending). Gaussians at one position keep their input order.
    size_t temp_bytes = g.temp_bytes;
    RGD3D_CUDA_TRY(cub::DeviceRadixSort::SortPairs(g.temp, temp_bytes, g.key_y, g.key_y_sorted, g.order, g.order_y,
                                                   static_cast<int>(n), 0, 32, stream));
    zx_key_kernel<<<blocks_for(n, kThreads), kThreads, 0, stream>>>(means3d, g.order_y, n, g.key_zx);
    RGD3D_CUDA_TRY(cudaGetLastError());
    temp_bytes = g.temp_bytes;
    RGD3D_CUDA_TRY(cub::DeviceRadixSort::SortPairs(g.temp, temp_bytes, g.key_zx, g.key_zx_sorted, g.order_y,
                                                   g.order_sorted, static_cast<int>(n), 0, 64, stream));
    rank_kernel<<<blocks_for(n, kThreads), kThreads, 0, stream>>>(g.order_sorted, n, g.rank);
    RGD3D_CUDA_TRY(cudaGetLastError());
    temp_bytes = g.temp_bytes;
    RGD3D_CUDA_TRY(cub::DeviceScan::InclusiveSum(g.temp, temp_bytes, g.touched, g.offsets, static_cast<int>(n),
                                                 stream));
  }
  summary_kernel<<<1, 1, 0, stream>>>(g.offsets, g.first_bad, n, summary);
  return cudaGetLastError();
}

cudaError_t bin_instances(const int64_t* batch_idx, int64_t n, int64_t batch_size, int height, int width,
                          const void* geometry, int64_t instances, void* binning, cudaStream_t stream) {
  Geometry g;
  RGD3D_CUDA_TRY(carve_geometry(const_cast<void*>(geometry), n, &g));
  const int tiles_x = tiles_x_of(width), tiles_per_item = tiles_x * tiles_y_of(height);
  const int64_t num_tiles = batch_size * tiles_per_item;
  Binning b;
  RGD3D_CUDA_TRY(carve_binning(binning, instances, num_tiles, &b));
  RGD3D_CUDA_TRY(cudaMemsetAsync(b.ranges, 0, num_tiles * sizeof(int2), stream));
  if (instances == 0) return cudaSuccess;
  constexpr int kThreads = 256;
  duplicate_kernel<<<blocks_for(n, kThreads), kThreads, 0, stream>>>(batch_idx, n, tiles_x, tiles_per_item, g, b);
  RGD3D_CUDA_TRY(cudaGetLastError());
  int tile_bits = 1;
  while ((int64_t(1) << tile_bits) < num_tiles) ++tile_bits;
  size_t temp_bytes = b.temp_bytes;
  RGD3D_CUDA_TRY(cub::DeviceRadixSort::SortPairs(b.temp, temp_bytes, b.keys, b.keys_sorted, b.gauss, b.gauss_sorted,
                                                 static_cast<int>(instances), 0, 32 + tile_bits, stream));
  ranges_kernel<<<blocks_for(instances, kThreads), kThreads, 0, stream>>>(b.keys_sorted, instances, b.ranges);
  return cudaGetLastError();
}

cudaError_t render_forward(const void* geometry, const void* binning, int64_t n, int64_t instances,
                           const float* features, int64_t channels, int64_t batch_size, int height, int width,
                           float alpha_min, float alpha_max, float t_min, float* out, float* final_t,
                           int32_t* n_contrib, cudaStream_t stream) {
  Geometry g;
  RGD3D_CUDA_TRY(carve_geometry(const_cast<void*>(geometry), n, &g));
  const int tiles_x = tiles_x_of(width), tiles_y = tiles_y_of(height);
  Binning b;
  RGD3D_CUDA_TRY(carve_binning(const_cast<void*>(binning), instances, batch_size * tiles_x * tiles_y, &b));
  const dim3 grid(tiles_x, tiles_y, static_cast<unsigned>(batch_size)), block(kTileSize, kTileSize);
  forward_kernel<<<grid, block, 0, stream>>>(g, b, features, channels, tiles_x, tiles_y, height, width, alpha_min,
                                             alpha_max, t_min, out, final_t, n_contrib);
  return cudaGetLastError();
}

cudaError_t render_backward(const void* geometry, const void* binning, int64_t n, int64_t instances,
                            const float* cov2d, const float* features, const float* grad_out, const float* final_t,
                            const int32_t* n_contrib, int64_t channels, int64_t batch_size, int height, int width,
                            float alpha_min, float alpha_max, float* grad_means2d, float* grad_conic,
                            float* grad_cov2d, float* grad_opacities, float* grad_features, cudaStream_t stream) {
  Geometry g;
  RGD3D_CUDA_TRY(carve_geometry(const_cast<void*>(geometry), n, &g));
  const int tiles_x = tiles_x_of(width), tiles_y = tiles_y_of(height);
  Binning b;
  RGD3D_CUDA_TRY(carve_binning(const_cast<void*>(binning), instances, batch_size * tiles_x * tiles_y, &b));
  const dim3 grid(tiles_x, tiles_y, static_cast<unsigned>(batch_size)), block(kTileSize, kTileSize);
  backward_kernel<<<grid, block, 0, stream>>>(g, b, features, grad_out, final_t, n_contrib, channels, tiles_x, tiles_y,
                                              height, width, alpha_min, alpha_max, grad_means2d, grad_conic,
                                              grad_opacities, grad_features);
  RGD3D_CUDA_TRY(cudaGetLastError());
  constexpr int kThreads = 256;
  if (n > 0) {
    conic_to_cov_kernel<<<blocks_for(n, kThreads), kThreads, 0, stream>>>(cov2d, grad_conic, g.touched, n,
                                                                          grad_cov2d);
  }
  return cudaGetLastError();
}

#undef RGD3D_CUDA_TRY

}  // namespace splat_cuda
}  // namespace rgd3d_plugin
