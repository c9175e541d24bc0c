// Per-tile forward and backward of the CPU splat. setup.py compiles this file once per CPU capability, with
// RGD3D_CPU_CAPABILITY naming the namespace: cpu_default with the baseline flags, and on x86-64 cpu_avx2 with
// -mavx2 -mfma (8-wide channel loops). Both with -fno-trapping-math: FP exceptions are never inspected here, and
// without trapping maths the compiler if-converts the clamps of the per-row alpha loop and vectorises it (same
// values). Part of the torch-free core: ../core/bev_gaussian_splat_core.cpp picks one variant at run time
// (../core/cpu_capability.h), and the adapters pass in their parallel-for.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <type_traits>
#include <vector>

#if defined(__SSE2__)
#include <xmmintrin.h>
#endif

#include "ops/bev_gaussian_splat_math.h"
#include "ops/cpu/core/bev_gaussian_splat_tiles.h"

#if !defined(RGD3D_CPU_CAPABILITY)
#error "compile this file through setup.py or csrc/openvino/CMakeLists.txt, which define RGD3D_CPU_CAPABILITY"
#endif

namespace rgd3d_plugin {
namespace RGD3D_CPU_CAPABILITY {
namespace {

using splat::kTileSize;
using splat::Splat2D;

// A tile's pixel rectangle.
struct TileRect {
  int64_t b, px0, py0, tw, th;
};

TileRect tile_rect(int64_t t, int64_t tiles_per_item, int64_t tiles_x, int64_t height, int64_t width) {
  const int64_t local = t % tiles_per_item;
  TileRect r;
  r.b = t / tiles_per_item;
  r.px0 = (local % tiles_x) * kTileSize;
  r.py0 = (local / tiles_x) * kTileSize;
  r.tw = std::min<int64_t>(kTileSize, width - r.px0);
  r.th = std::min<int64_t>(kTileSize, height - r.py0);
  return r;
}

// The part of a Gaussian's support square inside a tile, in tile-local pixels (inclusive).
template <typename T>
struct LocalRect {
  int64_t x0, x1, y0, y1;
  LocalRect(const Splat2D<T>& s, const TileRect& r)
      : x0(std::max<int64_t>(s.x0 - r.px0, 0)), x1(std::min<int64_t>(s.x1 - r.px0, r.tw - 1)),
        y0(std::max<int64_t>(s.y0 - r.py0, 0)), y1(std::min<int64_t>(s.y1 - r.py0, r.th - 1)) {}
};

// Narrows the tile-local columns [*x0, *x1] of row ly to the pixels inside the Gaussian's alpha_min ellipse
// (Binning::reach): the roots of ca dx^2 + 2 cb dy dx + cc dy^2 = reach. False when the row holds none.
template <typename T>
inline bool row_span(const Splat2D<T>& s, double reach, const TileRect& r, int64_t ly, int64_t* x0, int64_t* x1) {
  if (reach == std::numeric_limits<double>::infinity()) return true;
  const double dy = double(T(r.py0 + ly) - s.v), ca = s.ca, cb = s.cb, cc = s.cc;
  const double disc = reach * ca - (ca * cc - cb * cb) * dy * dy;
  if (!(disc >= 0)) return false;
  const double root = std::sqrt(disc), centre = double(s.u) - cb * dy / ca - double(r.px0);
  *x0 = std::max<int64_t>(*x0, static_cast<int64_t>(std::ceil(std::max(centre - root / ca, -1.0))));
  *x1 = std::min<int64_t>(*x1, static_cast<int64_t>(std::floor(std::min(centre + root / ca, double(kTileSize)))));
  return *x0 <= *x1;
}

constexpr int64_t kTilePixels = int64_t(kTileSize) * kTileSize;

// Returns f . g and adds w g to y, in one pass over g: the dot product in a fixed order with 8 independent
// partial sums, so that it vectorises without -ffast-math.
template <typename T>
inline T dot_and_axpy(const T* f, const T* g, T w, T* __restrict y, int64_t count) {
  T part[8] = {T(0), T(0), T(0), T(0), T(0), T(0), T(0), T(0)};
  int64_t c = 0;
  for (; c + 8 <= count; c += 8) {
    for (int j = 0; j < 8; ++j) {
      part[j] += f[c + j] * g[c + j];
      y[c + j] += w * g[c + j];
    }
  }
  for (; c < count; ++c) {
    part[0] += f[c] * g[c];
    y[c] += w * g[c];
  }
  return ((part[0] + part[1]) + (part[2] + part[3])) + ((part[4] + part[5]) + (part[6] + part[7]));
}

// alpha (0 = skipped), G and the offsets of one Gaussian along tile-local pixels [x0, x1] of one row.
// Branch-free so that it vectorises; forward and backward call it alike, so they see the same alphas.
template <typename T>
inline void row_alphas(const Splat2D<T>& s, int64_t px_first, int py, int64_t count, T alpha_min, T alpha_max,
                       T* __restrict alpha, T* __restrict gval, T* __restrict dxs, T* __restrict dys) {
  for (int64_t i = 0; i < count; ++i) {
    alpha[i] = splat::pixel_alpha(s, splat::gaussian_power(s, static_cast<int>(px_first + i), py, dxs + i, dys + i),
                                  alpha_min, alpha_max, gval + i);
  }
}

// Writes `count` values of one output row; a full, 64-byte-aligned float row of a tile (one cache line) goes
// out as non-temporal stores, written without first being read (measured 2 to 3x faster than cached stores
// here, even with a 480 MB last-level cache).
template <typename T>
inline void store_row(T* dst, const T* src, int64_t count) {
#if defined(__SSE2__)
  if constexpr (std::is_same_v<T, float>) {
    if (count == kTileSize && reinterpret_cast<uintptr_t>(dst) % 64 == 0) {
      for (int i = 0; i < kTileSize; i += 4) _mm_stream_ps(dst + i, _mm_loadu_ps(src + i));
      return;
    }
  }
#endif
  std::copy(src, src + count, dst);
}

// One tile row of the output, all channels: out[c][lx] = sum over the row's weight rows e (compositing order)
// of features[g_e][c] * w_e[lx]. float: blocks of 4 channels x 16 pixels stay in eight 8-wide registers (GCC / clang
// vector types: AVX2 + FMA in that build, SSE pairs in the baseline one), so each output cache line is written
// once, straight from the accumulators.
template <typename T>
inline void composite_row(const std::vector<int32_t>& entries, const int32_t* entry_gauss, const T* weights,
                          const T* features, int64_t channels, T* dst, int64_t channel_stride, int64_t count) {
  int64_t c0 = 0;
#if defined(__GNUC__)
  if constexpr (std::is_same_v<T, float>) {
    using F8 = float __attribute__((vector_size(32)));
    constexpr int64_t kBlock = 4;
    for (; c0 + kBlock <= channels; c0 += kBlock) {
      F8 acc[2 * kBlock] = {};
      for (const int32_t e : entries) {
        // memcpy: unaligned vector moves (the rows are only float-aligned; clang does not honour a typedef
        // that lowers a vector type's alignment, and emitted aligned moves that fault).
        F8 lo, hi;
        std::memcpy(&lo, weights + int64_t(e) * kTileSize, sizeof(F8));
        std::memcpy(&hi, weights + int64_t(e) * kTileSize + 8, sizeof(F8));
        const float* f = features + int64_t(entry_gauss[e]) * channels + c0;
#pragma GCC unroll 4
        for (int64_t cc = 0; cc < kBlock; ++cc) {
          acc[2 * cc] += f[cc] * lo;
          acc[2 * cc + 1] += f[cc] * hi;
        }
      }
      for (int64_t cc = 0; cc < kBlock; ++cc) {
        float row[kTileSize];
        std::memcpy(row, &acc[2 * cc], sizeof(F8));
        std::memcpy(row + 8, &acc[2 * cc + 1], sizeof(F8));
        store_row(dst + (c0 + cc) * channel_stride, row, count);
      }
    }
  }
#endif
  for (; c0 < channels; ++c0) {
    T acc[kTileSize] = {};
    for (const int32_t e : entries) {
      const T* w = weights + int64_t(e) * kTileSize;
      const T f = features[int64_t(entry_gauss[e]) * channels + c0];
      for (int i = 0; i < kTileSize; ++i) acc[i] += f * w[i];
    }
    store_row(dst + c0 * channel_stride, acc, count);
  }
}

// The inverse gather: dst[lx * channels + c] = src[c * channel_stride + lx], with 4 x 4 register transposes
// when C % 4 == 0 (float), so that a tile of dL/dout is read a cache line at a time.
template <typename T>
inline void load_tile_row(const T* src, int64_t channel_stride, T* dst, int64_t channels, int64_t count) {
#if defined(__SSE2__)
  if constexpr (std::is_same_v<T, float>) {
    if (channels % 4 == 0) {
      const int64_t full = count / 4 * 4;
      // Channels outside, pixels inside: the same pixel of every channel plane often maps to one L1 set (a
      // plane of 320 x 320 floats is a multiple of 4 kB), so each plane's line is used up before moving on.
      for (int64_t c = 0; c < channels; c += 4) {
        for (int64_t i = 0; i < full; i += 4) {
          __m128 r0 = _mm_loadu_ps(src + (c + 0) * channel_stride + i);
          __m128 r1 = _mm_loadu_ps(src + (c + 1) * channel_stride + i);
          __m128 r2 = _mm_loadu_ps(src + (c + 2) * channel_stride + i);
          __m128 r3 = _mm_loadu_ps(src + (c + 3) * channel_stride + i);
          _MM_TRANSPOSE4_PS(r0, r1, r2, r3);
          _mm_storeu_ps(dst + (i + 0) * channels + c, r0);
          _mm_storeu_ps(dst + (i + 1) * channels + c, r1);
          _mm_storeu_ps(dst + (i + 2) * channels + c, r2);
          _mm_storeu_ps(dst + (i + 3) * channels + c, r3);
        }
      }
      for (int64_t i = full; i < count; ++i) {
        for (int64_t c = 0; c < channels; ++c) dst[i * channels + c] = src[c * channel_stride + i];
      }
      return;
    }
  }
#endif
  for (int64_t c = 0; c < channels; ++c) {
    for (int64_t i = 0; i < count; ++i) dst[i * channels + c] = src[c * channel_stride + i];
  }
}

// Makes the non-temporal stores of this thread visible before the kernel returns.
inline void store_fence() {
#if defined(__SSE2__)
  _mm_sfence();
#endif
}

// Zeros (T = 1, no contributor) for the run of empty tiles [t0, t1) of one tile row. A run across the whole map
// width is, per channel, one contiguous block of rows: written at the speed of a plain zero-fill.
template <typename T>
void fill_empty_run(int64_t t0, int64_t t1, const Binning<T>& bin, int64_t channels, int64_t height, int64_t width,
                    T* out, T* final_t, int32_t* n_contrib) {
  const TileRect r = tile_rect(t0, bin.tiles_per_item, bin.tiles_x, height, width);
  const int64_t run_w = std::min<int64_t>(r.px0 + (t1 - t0) * kTileSize, width) - r.px0;
  const int64_t rows = run_w == width ? 1 : r.th, span = run_w == width ? r.th * width : run_w;
  for (int64_t c = 0; c < channels; ++c) {
    T* plane = out + ((r.b * channels + c) * height + r.py0) * width + r.px0;
    for (int64_t ly = 0; ly < rows; ++ly) std::fill(plane + ly * width, plane + ly * width + span, T(0));
  }
  for (int64_t ly = 0; ly < rows; ++ly) {
    const int64_t pix = ((r.b * height + r.py0) + ly) * width + r.px0;
    std::fill(final_t + pix, final_t + pix + span, T(1));
    std::fill(n_contrib + pix, n_contrib + pix + span, 0);
  }
}

// One Gaussian over one full 16-pixel tile row, front-to-back state in `trans`, `done` and `last` (16 each):
// the alpha of every pixel in [x0, x1] (0 elsewhere), then the compositing step of the per-pixel definition,
// written branch-free over the 16 lanes so that it vectorises. Writes the weights alpha T into w (0 where the
// pixel takes nothing) and returns how many pixels stopped here; *any says whether some pixel took a weight.
template <typename T>
inline int64_t composite_step(const Splat2D<T>& s, int64_t px0, int py, int64_t x0, int64_t x1, int32_t depth_rank,
                              T alpha_min, T alpha_max, T t_min, T* __restrict trans, int32_t* __restrict done,
                              int32_t* __restrict last, T* __restrict w, bool* any) {
  T alpha[kTileSize], unused_g[kTileSize], unused_dx[kTileSize], unused_dy[kTileSize];
  row_alphas(s, px0, py, kTileSize, alpha_min, alpha_max, alpha, unused_g, unused_dx, unused_dy);
  for (int i = 0; i < kTileSize; ++i) alpha[i] = (i >= x0 && i <= x1) ? alpha[i] : T(0);
  int32_t stopped = 0, taken = 0;
  for (int i = 0; i < kTileSize; ++i) {
    const T a = alpha[i], next = trans[i] * (T(1) - a);
    const int32_t live = (a != T(0)) & (done[i] == 0);
    const int32_t stop = live & (next < t_min);  // stops this pixel without adding this Gaussian
    const int32_t add = live & (stop ^ 1);
    w[i] = add ? a * trans[i] : T(0);
    trans[i] = add ? next : trans[i];
    last[i] = add ? depth_rank : last[i];
    done[i] |= stop;
    stopped += stop;
    taken |= add;
  }
  *any = taken != 0;
  return stopped;
}

// Per tile, two passes. First the Gaussians in compositing order, each over the rows of its support: every pixel
// sees its Gaussians front to back, exactly as the per-pixel definition, and each (Gaussian, row) with a
// non-zero weight alpha T becomes one 16-wide row of the tile's weight matrix. Then, per row, the weight rows
// times the features give the output (composite_row), so the channel work is a small dense product.
template <typename T>
void forward_kernel(const Binning<T>& bin, const T* features, int64_t channels, int64_t batch_size, int64_t height,
                    int64_t width, T alpha_min, T alpha_max, T t_min, T* out, T* final_t, int32_t* n_contrib,
                    const core::ParallelFor& parallel_for) {
  // In parallel over tile rows, so that each run of empty tiles is zero-filled in one go.
  const int64_t num_bands = batch_size * (bin.tiles_per_item / bin.tiles_x);
  parallel_for(0, num_bands, 1, [&](int64_t lo, int64_t hi) {
    std::vector<T> weights;              // [E, 16] the tile's weight rows
    std::vector<int32_t> entry_gauss;    // [E] their Gaussians
    std::vector<int32_t> row_entries[kTileSize];  // per tile row, its weight rows in compositing order
    const T zeros[kTileSize] = {};
    T trans[kTilePixels];  // tile-local state, 16 pixels per row whatever the tile's width
    int32_t last[kTilePixels], done[kTilePixels];
    for (int64_t band = lo; band < hi; ++band) {
      const int64_t row_first = band * bin.tiles_x, row_end = row_first + bin.tiles_x;
      int64_t empty_from = row_first;
      for (int64_t t = row_first; t < row_end; ++t) {
        if (bin.tile_begin[t] == bin.tile_begin[t + 1]) continue;  // nothing lands: part of a run of zeros
        if (t > empty_from) fill_empty_run(empty_from, t, bin, channels, height, width, out, final_t, n_contrib);
        empty_from = t + 1;
        const TileRect r = tile_rect(t, bin.tiles_per_item, bin.tiles_x, height, width);
        const int64_t begin = bin.tile_begin[t], end = bin.tile_begin[t + 1];
        weights.clear();
        entry_gauss.clear();
        for (auto& entries : row_entries) entries.clear();
        std::fill(trans, trans + kTilePixels, T(1));
        std::fill(last, last + kTilePixels, 0);
        std::fill(done, done + kTilePixels, 0);
        int64_t active = r.tw * r.th;
        for (int64_t pos = begin; pos < end && active > 0; ++pos) {
          const int32_t g = bin.inst_gauss[pos];
          const Splat2D<T>& s = bin.splats[g];
          const LocalRect<T> lr(s, r);
          const double reach = bin.reach[g];
          for (int64_t ly = lr.y0; ly <= lr.y1; ++ly) {
            int64_t x0 = lr.x0, x1 = lr.x1;
            if (!row_span(s, reach, r, ly, &x0, &x1)) continue;
            const int64_t entry = static_cast<int64_t>(entry_gauss.size());
            weights.resize((entry + 1) * kTileSize);
            const int64_t p = ly * kTileSize;
            bool any = false;
            active -= composite_step(s, r.px0, static_cast<int>(r.py0 + ly), x0, x1,
                                     static_cast<int32_t>(pos - begin + 1), alpha_min, alpha_max, t_min, trans + p,
                                     done + p, last + p, weights.data() + entry * kTileSize, &any);
            if (any) {
              entry_gauss.push_back(g);
              row_entries[ly].push_back(static_cast<int32_t>(entry));
            }
          }
        }
        for (int64_t ly = 0; ly < r.th; ++ly) {
          const int64_t pix = (r.b * height + r.py0 + ly) * width + r.px0;
          std::copy(trans + ly * kTileSize, trans + ly * kTileSize + r.tw, final_t + pix);
          std::copy(last + ly * kTileSize, last + ly * kTileSize + r.tw, n_contrib + pix);
          T* dst = out + (r.b * channels * height + r.py0 + ly) * width + r.px0;
          if (row_entries[ly].empty()) {
            for (int64_t c = 0; c < channels; ++c) store_row(dst + c * height * width, zeros, r.tw);
          } else {
            composite_row(row_entries[ly], entry_gauss.data(), weights.data(), features, channels, dst,
                          height * width, r.tw);
          }
        }
      }
      if (row_end > empty_from) {
        fill_empty_run(empty_from, row_end, bin, channels, height, width, out, final_t, n_contrib);
      }
    }
    store_fence();
  });
}

// Back to front per tile, from the deepest last contributor of its pixels. Each (tile, Gaussian) instance
// sums its pixels' partial gradients into its own slot; a second pass reduces each Gaussian's slots in order.
template <typename T>
void backward_kernel(const Binning<T>& bin, const T* grad_out, const T* cov2d, const T* features,
                     const T* final_t, const int32_t* n_contrib, int64_t n, int64_t channels, int64_t batch_size,
                     int64_t height, int64_t width, T alpha_min, T alpha_max, T* grad_means2d, T* grad_cov2d,
                     T* grad_opacities, T* grad_features, const core::ParallelFor& parallel_for) {
  constexpr int kGeo = 6;  // du, dv, dconic (3), dopacity
  const int64_t instances = bin.gauss_begin[n];
  std::vector<T> slot_feat(instances * channels, T(0));
  std::vector<T> slot_geo(instances * kGeo, T(0));
  const int64_t num_tiles = batch_size * bin.tiles_per_item;
  parallel_for(0, num_tiles, 1, [&](int64_t lo, int64_t hi) {
    std::vector<T> grad_tile(kTilePixels * channels);
    T trans[kTilePixels];  // after the last contributor, rebuilt back to front by T / (1 - alpha)
    T after[kTilePixels];  // sum over the later contributors of (f . dL/dout) alpha T
    int32_t last[kTilePixels];
    T row_alpha[kTileSize], row_g[kTileSize], row_dx[kTileSize], row_dy[kTileSize];
    for (int64_t t = lo; t < hi; ++t) {
      const int64_t begin = bin.tile_begin[t];
      if (begin == bin.tile_begin[t + 1]) continue;
      const TileRect r = tile_rect(t, bin.tiles_per_item, bin.tiles_x, height, width);
      int32_t deepest = 0;
      for (int64_t ly = 0; ly < r.th; ++ly) {
        const int64_t pix = (r.b * height + r.py0 + ly) * width + r.px0;
        for (int64_t lx = 0; lx < r.tw; ++lx) {
          const int64_t p = ly * r.tw + lx;
          trans[p] = final_t[pix + lx];
          last[p] = n_contrib[pix + lx];
          after[p] = T(0);
          deepest = std::max(deepest, last[p]);
        }
      }
      if (deepest == 0) continue;
      for (int64_t ly = 0; ly < r.th; ++ly) {  // gather the tile's dL/dout pixel-major
        load_tile_row<T>(grad_out + (r.b * channels * height + r.py0 + ly) * width + r.px0, height * width,
                         grad_tile.data() + ly * r.tw * channels, channels, r.tw);
      }
      for (int64_t k = deepest - 1; k >= 0; --k) {
        const int64_t pos = begin + k;
        const int32_t g = bin.inst_gauss[pos];
        const Splat2D<T>& s = bin.splats[g];
        const LocalRect<T> lr(s, r);
        const double reach = bin.reach[g];
        const T* f = features + int64_t(g) * channels;
        const int64_t slot = bin.inst_slot[pos];
        T* sf = slot_feat.data() + slot * channels;
        T geo[kGeo] = {T(0), T(0), T(0), T(0), T(0), T(0)};
        for (int64_t ly = lr.y0; ly <= lr.y1; ++ly) {
          int64_t x0 = lr.x0, x1 = lr.x1;
          if (!row_span(s, reach, r, ly, &x0, &x1)) continue;
          const int64_t count = x1 - x0 + 1;
          row_alphas(s, r.px0 + x0, static_cast<int>(r.py0 + ly), count, alpha_min, alpha_max, row_alpha,
                     row_g, row_dx, row_dy);
          for (int64_t i = 0; i < count; ++i) {
            const int64_t p = ly * r.tw + x0 + i;
            const T alpha = row_alpha[i];
            if (alpha == T(0) || k >= last[p]) continue;
            trans[p] = trans[p] / (T(1) - alpha);
            const T w = alpha * trans[p];
            const T fg = dot_and_axpy(f, grad_tile.data() + p * channels, w, sf, channels);  // also sf += w dL/dout
            const T dalpha = trans[p] * fg - after[p] / (T(1) - alpha);
            after[p] += fg * w;
            splat::alpha_backward(s, row_g[i], row_dx[i], row_dy[i], alpha_max, dalpha, geo);
          }
        }
        for (int i = 0; i < kGeo; ++i) slot_geo[slot * kGeo + i] = geo[i];
      }
    }
  });
  parallel_for(0, n, 256, [&](int64_t lo, int64_t hi) {
    for (int64_t g = lo; g < hi; ++g) {
      T geo[kGeo] = {T(0), T(0), T(0), T(0), T(0), T(0)};
      T* gf = grad_features + g * channels;
      std::fill(gf, gf + channels, T(0));
      for (int64_t slot = bin.gauss_begin[g]; slot < bin.gauss_begin[g + 1]; ++slot) {
        const T* sf = slot_feat.data() + slot * channels;
        for (int64_t c = 0; c < channels; ++c) gf[c] += sf[c];
        for (int i = 0; i < kGeo; ++i) geo[i] += slot_geo[slot * kGeo + i];
      }
      grad_means2d[2 * g] = geo[0];
      grad_means2d[2 * g + 1] = geo[1];
      grad_opacities[g] = geo[5];
      if (bin.gauss_begin[g] == bin.gauss_begin[g + 1]) {  // culled, maybe singular: no conic chain rule
        grad_cov2d[3 * g] = grad_cov2d[3 * g + 1] = grad_cov2d[3 * g + 2] = T(0);
        continue;
      }
      splat::conic_backward(cov2d[3 * g], cov2d[3 * g + 1], cov2d[3 * g + 2], geo[2], geo[3], geo[4],
                            grad_cov2d + 3 * g, grad_cov2d + 3 * g + 1, grad_cov2d + 3 * g + 2);
    }
  });
}

}  // namespace

template <typename T>
TileKernels<T> tile_kernels() {
  return {&forward_kernel<T>, &backward_kernel<T>};
}

template TileKernels<float> tile_kernels<float>();
template TileKernels<double> tile_kernels<double>();

}  // namespace RGD3D_CPU_CAPABILITY
}  // namespace rgd3d_plugin
