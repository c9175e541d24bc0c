// The squared centre distance that every backend of `circle_nms` compares; CUDA headers only, so the kernel
// compiles with plain nvcc.
#pragma once

#if defined(__CUDACC__)
#define RGD3D_HOST_DEVICE __host__ __device__
#else
#define RGD3D_HOST_DEVICE
#endif

namespace rgd3d_plugin {
namespace nms {

// (dx * dx) + (dy * dy) rounded after every operation, as the torch reference computes
// `(centers - centre).square().sum(-1)`: never contracted into a fused multiply-add, so every backend
// suppresses the same candidates.
inline RGD3D_HOST_DEVICE float squared_distance(float dx, float dy) {
#if defined(__CUDA_ARCH__)
  return __fadd_rn(__fmul_rn(dx, dx), __fmul_rn(dy, dy));
#else
  volatile float x2 = dx * dx;  // volatile: the host compiler may not fuse the product into the sum
  volatile float y2 = dy * dy;
  return x2 + y2;
#endif
}

inline RGD3D_HOST_DEVICE double squared_distance(double dx, double dy) {
#if defined(__CUDA_ARCH__)
  return __dadd_rn(__dmul_rn(dx, dx), __dmul_rn(dy, dy));
#else
  volatile double x2 = dx * dx;
  volatile double y2 = dy * dy;
  return x2 + y2;
#endif
}

}  // namespace nms
}  // namespace rgd3d_plugin
