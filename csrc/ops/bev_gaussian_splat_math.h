// Per-Gaussian and per-pixel maths of the BEV Gaussian splat, shared by the CPU and CUDA kernels so
// the two cannot drift. Plain C++/CUDA: no ATen. The contract is in docs/ops.md.
#pragma once

#include <cmath>
#include <cstdint>
#include <cstring>

#if defined(__CUDACC__)
#define RGD3D_HD __host__ __device__ __forceinline__
#else
#define RGD3D_HD inline
#endif

// Host code built once per CPU capability (csrc/ops/cpu/capability/, compiled by setup.py with e.g. -mavx2) gets
// these inline functions in a namespace of its own, so that the linker never merges an AVX2 copy of one into the
// baseline code (ATen's vectorised headers do the same). Types stay outside: every translation unit shares them.
#if defined(RGD3D_CPU_CAPABILITY)
#define RGD3D_SPLAT_FUNCTIONS inline namespace RGD3D_CPU_CAPABILITY
#else
#define RGD3D_SPLAT_FUNCTIONS inline namespace baseline
#endif

namespace rgd3d_plugin {
namespace splat {

// Pixel side of a tile. Tiles only bin the work: the result does not depend on this value.
constexpr int kTileSize = 16;

// What the kernels keep of one Gaussian: its conic (inverse 2D covariance) and the pixel square it may touch.
template <typename T>
struct Splat2D {
  T u, v;          // centre in pixel units
  T ca, cb, cc;    // conic [[ca, cb], [cb, cc]]
  T opacity;
  int x0, y0, x1, y1;  // inclusive pixel bounds of the support square clipped to the map; empty if x0 > x1
};

RGD3D_SPLAT_FUNCTIONS {

#if defined(__CUDACC__)
template <typename T> RGD3D_HD T sqrt_(T x) { return ::sqrt(x); }
template <typename T> RGD3D_HD T exp_(T x) { return ::exp(x); }
template <typename T> RGD3D_HD T ceil_(T x) { return ::ceil(x); }
template <typename T> RGD3D_HD T floor_(T x) { return ::floor(x); }
#else
template <typename T> RGD3D_HD T sqrt_(T x) { return std::sqrt(x); }
template <typename T> RGD3D_HD T exp_(T x) { return std::exp(x); }
template <typename T> RGD3D_HD T ceil_(T x) { return std::ceil(x); }
template <typename T> RGD3D_HD T floor_(T x) { return std::floor(x); }
#endif

// Conic and support square of a Gaussian with pixel-unit covariance [[a, b], [b, c]].
// Returns false (and an empty square) when the covariance is not positive definite or the square
// misses the H x W map. radius = ceil(3 sqrt(lambda_max)), lambda_max = m + sqrt(max(0.1, m^2 - det)).
template <typename T>
RGD3D_HD bool prepare_splat(T u, T v, T a, T b, T c, T opacity, int height, int width, Splat2D<T>* s) {
  s->u = u;
  s->v = v;
  s->opacity = opacity;
  s->x0 = 1;
  s->x1 = 0;
  s->y0 = 1;
  s->y1 = 0;
  const T det = a * c - b * b;
  // `!(x > 0)` also rejects NaN.
  if (!(det > T(0)) || !(a > T(0)) || !(u == u) || !(v == v)) return false;
  const T inv = T(1) / det;
  s->ca = c * inv;
  s->cb = -b * inv;
  s->cc = a * inv;
  const T mid = T(0.5) * (a + c);
  const T disc = mid * mid - det;
  const T lambda = mid + sqrt_(disc > T(0.1) ? disc : T(0.1));
  const T radius = ceil_(T(3) * sqrt_(lambda));
  // Pixel k is inside when |k - u| <= radius. Clamp in floating point before the int cast (no overflow).
  const T lo_x = ceil_(u - radius), hi_x = floor_(u + radius);
  const T lo_y = ceil_(v - radius), hi_y = floor_(v + radius);
  if (hi_x < T(0) || hi_y < T(0) || lo_x > T(width - 1) || lo_y > T(height - 1)) return false;
  s->x0 = lo_x < T(0) ? 0 : static_cast<int>(lo_x);
  s->y0 = lo_y < T(0) ? 0 : static_cast<int>(lo_y);
  s->x1 = hi_x > T(width - 1) ? width - 1 : static_cast<int>(hi_x);
  s->y1 = hi_y > T(height - 1) ? height - 1 : static_cast<int>(hi_y);
  return true;
}

// Whether Gaussian a composites before Gaussian b of the same frame, from their centres (x, y, z) (ref §12):
// z descending with NaN last, then x ascending, then y ascending. Neither before the other: the same position,
// left in input order by the caller's stable sort. -0 equals +0. Only Gaussians that touch the map are sorted,
// and their x and y are finite. The CUDA kernels sort by radix keys that give the same order.
template <typename T>
RGD3D_HD bool composites_before(const T* a, const T* b) {
  const bool a_nan = !(a[2] == a[2]), b_nan = !(b[2] == b[2]);
  if (a_nan != b_nan) return b_nan;
  if (!a_nan && a[2] != b[2]) return a[2] > b[2];
  if (a[0] != b[0]) return a[0] < b[0];
  return a[1] < b[1];
}

RGD3D_HD bool in_support(int px, int py, int x0, int y0, int x1, int y1) {
  return px >= x0 && px <= x1 && py >= y0 && py <= y1;
}

// Exponent -0.5 d^T conic d of the Gaussian at pixel (px, py), d = pixel - centre.
template <typename T>
RGD3D_HD T gaussian_power(const Splat2D<T>& s, int px, int py, T* dx, T* dy) {
  *dx = T(px) - s.u;
  *dy = T(py) - s.v;
  return T(-0.5) * (s.ca * *dx * *dx + s.cc * *dy * *dy) - s.cb * *dx * *dy;
}

// exp for the compositing weights. float: a branch-free Cephes-style polynomial (about 1 ulp on the range
// used, exponents <= 0), so the CPU compiler vectorises the per-row alpha loop and CPU and CUDA share the
// arithmetic; double (gradcheck): the library exp.
RGD3D_HD float splat_exp(float x) {
  // Two unconditional clamps and an integer floor step: the same values as nested selects, but a loop over
  // pixels stays if-convertible (vectorises; the CPU kernels also build without trapping-math).
  x = x < -87.0f ? -87.0f : x;
  x = x > 88.0f ? 88.0f : x;
  const float fx = x * 1.44269504088896341f + 0.5f;
  int32_t n = static_cast<int32_t>(fx);
  n -= static_cast<int32_t>(static_cast<float>(n) > fx);  // floor
  const float nf = static_cast<float>(n);
  const float r = x - nf * 0.693359375f + nf * 2.12194440e-4f;
  float p = 1.9875691500e-4f;
  p = p * r + 1.3981999507e-3f;
  p = p * r + 8.3334519073e-3f;
  p = p * r + 4.1665795894e-2f;
  p = p * r + 1.6666665459e-1f;
  p = p * r + 5.0000001201e-1f;
  p = p * r * r + r + 1.0f;
  const int32_t bits = (n + 127) << 23;
  float scale;
  std::memcpy(&scale, &bits, sizeof(scale));
  return p * scale;
}
RGD3D_HD double splat_exp(double x) { return exp_(x); }

// alpha of the Gaussian at a pixel given its exponent, or 0 when it is below alpha_min (skipped); *g = G.
// Branch-free, so that a loop over a row of pixels vectorises.
template <typename T>
RGD3D_HD T pixel_alpha(const Splat2D<T>& s, T power, T alpha_min, T alpha_max, T* g) {
  const T e = splat_exp(power);
  *g = e;
  const T a = s.opacity * e;
  const T alpha = a < alpha_max ? a : alpha_max;
  return alpha < alpha_min ? T(0) : alpha;
}

// Per-(pixel, Gaussian) gradients, given dL/dalpha. Adds into grad = (du, dv, dca, dcb, dcc, dopacity).
// The clamp at alpha_max has zero derivative.
template <typename T>
RGD3D_HD void alpha_backward(const Splat2D<T>& s, T g, T dx, T dy, T alpha_max, T dalpha, T* grad) {
  if (!(s.opacity * g < alpha_max)) return;
  grad[5] += g * dalpha;
  const T dpower = s.opacity * g * dalpha;  // d alpha / d power = opacity * G
  // power = -0.5 ca dx^2 - cb dx dy - 0.5 cc dy^2, dx = px - u.
  grad[0] += dpower * (s.ca * dx + s.cb * dy);
  grad[1] += dpower * (s.cb * dx + s.cc * dy);
  grad[2] += dpower * T(-0.5) * dx * dx;
  grad[3] += dpower * -dx * dy;
  grad[4] += dpower * T(-0.5) * dy * dy;
}

// Chain rule from the conic (ca, cb, cc) = inverse of [[a, b], [b, c]] back to (a, b, c).
template <typename T>
RGD3D_HD void conic_backward(T a, T b, T c, T dca, T dcb, T dcc, T* da, T* db, T* dc) {
  const T det = a * c - b * b;
  const T inv2 = T(1) / (det * det);
  *da = inv2 * (-c * c * dca + b * c * dcb - b * b * dcc);
  *db = inv2 * (T(2) * b * c * dca - (a * c + b * b) * dcb + T(2) * a * b * dcc);
  *dc = inv2 * (-b * b * dca + a * b * dcb - a * a * dcc);
}

}  // RGD3D_SPLAT_FUNCTIONS
}  // namespace splat
}  // namespace rgd3d_plugin
