// giga's CPU Gaussian rasteriser: shared constants, small math and the stage declarations.
//
// The math mirrors giga/renderer/rasterize_torch.py line for line (that module is the reference the
// parity tests hold this one to). Pixel (u, v) has its centre at (u, v) (OpenCV), the camera looks
// down +z, and the stages are those of gsplat: per-Gaussian projection, binning into 16x16 tiles
// in depth order, per-tile front-to-back compositing, and the same three backwards.
#pragma once

#include <cmath>
#include <cstdint>
#include <vector>

namespace giga {

constexpr int TILE = 16;             // tile side in pixels
constexpr int TILE_PIXELS = TILE * TILE;
constexpr double ALPHA_MIN = 1.0 / 255.0;  // a Gaussian weaker than this at a pixel is skipped
constexpr double ALPHA_MAX = 0.99;   // alpha is clamped here (Kerbl et al.)
constexpr double T_MIN = 1e-4;       // a pixel stops before transmittance would fall below this
constexpr int64_t PARALLEL_MIN = 4096;  // less work (Gaussians, tile entries) runs on one thread
constexpr int GRAD_2D = 10;          // per-Gaussian 2D gradients: u, v, conic a, b, c, opacity, rgb, z

struct Camera {
  double R[9], t[3];         // cam_T_world rotation (row-major) and translation
  double fx, fy, cx, cy;
  int width, height;
  double near_plane, eps2d;
  int tiles_x() const { return (width + TILE - 1) / TILE; }
  int tiles_y() const { return (height + TILE - 1) / TILE; }
};

// Row-major 3x3 rotation of a unit quaternion (w, x, y, z).
template <typename T>
inline void quat_to_rot(const T q[4], T R[9]) {
  const T w = q[0], x = q[1], y = q[2], z = q[3];
  R[0] = 1 - 2 * (y * y + z * z); R[1] = 2 * (x * y - w * z);     R[2] = 2 * (x * z + w * y);
  R[3] = 2 * (x * y + w * z);     R[4] = 1 - 2 * (x * x + z * z); R[5] = 2 * (y * z - w * x);
  R[6] = 2 * (x * z - w * y);     R[7] = 2 * (y * z + w * x);     R[8] = 1 - 2 * (x * x + y * y);
}

// Per-Gaussian projection results: views into tensors the caller owns (gsplat's explicit state).
template <typename T>
struct Projected {
  T* xy;          // [N, 2] mean in pixels (u, v)
  T* conic;       // [N, 3] inverse 2D covariance (a, b, c): sigma = a dx^2 / 2 + b dx dy + c dy^2 / 2
  T* z;           // [N] view-space depth
  int32_t* rect;  // [N, 4] inclusive pixel box x0, y0, x1, y1 clipped to the image; x1 < x0: culled
};

// Stage 1: project every Gaussian (OpenMP over Gaussians).
template <typename T>
void project_forward(const T* means, const T* quats, const T* scales, const T* opacities, int64_t n,
                     const Camera& cam, const Projected<T>& out);

// Stage 2: bin visible Gaussians into tiles; each tile's list is sorted by (depth, index).
template <typename T>
void bin_tiles(const Projected<T>& proj, int64_t n, const Camera& cam, std::vector<int32_t>& offsets,
               std::vector<int32_t>& ids);

// Stage 3: composite each tile front to back (OpenMP over tiles). Writes color [H, W, 3],
// depth [H, W], alpha [H, W], final transmittance [H, W] and per-pixel list end [H, W].
template <typename T>
void composite_forward(const Projected<T>& proj, const T* opacities, const T* colors, const T* background,
                       const Camera& cam, const int32_t* offsets, const int32_t* ids, T* color, T* depth,
                       T* alpha, T* t_final, int32_t* last);

// Backward of stage 3: per-Gaussian 2D gradients [N, GRAD_2D], back to front as gsplat does.
template <typename T>
void composite_backward(const Projected<T>& proj, const T* opacities, const T* colors, const T* background,
                        const Camera& cam, const int32_t* offsets, const int32_t* ids, const T* t_final,
                        const int32_t* last, const T* g_color, const T* g_depth, const T* g_alpha, int64_t n,
                        T* grad2d);

// Backward of stage 1: chain the 2D gradients to means, quats, scales, opacities and colors.
template <typename T>
void project_backward(const T* means, const T* quats, const T* scales, const Projected<T>& proj,
                      const T* grad2d, int64_t n, const Camera& cam, T* g_means, T* g_quats, T* g_scales,
                      T* g_opacities, T* g_colors);

}  // namespace giga
