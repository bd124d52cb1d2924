// Stage 1 and its backward: a 3D Gaussian to a 2D conic by EWA splatting, and the chain rule back.
#include <algorithm>

#include "rasterize.h"

namespace giga {
namespace {

// Everything the forward computes per Gaussian and the backward needs again (recomputed, not stored).
template <typename T>
struct Geometry {
  T q[4], qnorm;  // normalised quaternion and the input's norm
  T Rq[9];        // its rotation
  T M[9];         // Rq diag(scales): Sigma = M M^T
  T W[9];         // camera rotation
  T Sc[9];        // view-space covariance W Sigma W^T
  T p[3];         // view-space mean
  T tx, ty;       // x/z and y/z clamped to the view widened by 30 % (as 3DGS and gsplat do)
  bool free_x, free_y;  // the clamps were inactive (they pass gradients)
  T J[6];         // [2, 3] projection Jacobian at the clamped tx, ty
  T cov[3];       // 2D covariance (a, b, c) with the low-pass eps2d
};

template <typename T>
inline void matmul3(const T* A, const T* B, T* C) {  // C = A B, 3x3
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) C[3 * i + j] = A[3 * i] * B[j] + A[3 * i + 1] * B[3 + j] + A[3 * i + 2] * B[6 + j];
}

template <typename T>
inline void matmul3_bt(const T* A, const T* B, T* C) {  // C = A B^T, 3x3
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j)
      C[3 * i + j] = A[3 * i] * B[3 * j] + A[3 * i + 1] * B[3 * j + 1] + A[3 * i + 2] * B[3 * j + 2];
}

template <typename T>
inline void matmul3_at(const T* A, const T* B, T* C) {  // C = A^T B, 3x3
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) C[3 * i + j] = A[i] * B[j] + A[3 + i] * B[3 + j] + A[6 + i] * B[6 + j];
}

// False when the Gaussian is behind the near plane.
template <typename T>
bool geometry(const T* mean, const T* quat, const T* scale, const Camera& cam, Geometry<T>& g) {
  for (int k = 0; k < 9; ++k) g.W[k] = static_cast<T>(cam.R[k]);
  for (int r = 0; r < 3; ++r)
    g.p[r] = g.W[3 * r] * mean[0] + g.W[3 * r + 1] * mean[1] + g.W[3 * r + 2] * mean[2] + static_cast<T>(cam.t[r]);
  if (!(g.p[2] >= static_cast<T>(cam.near_plane))) return false;

  g.qnorm = std::sqrt(quat[0] * quat[0] + quat[1] * quat[1] + quat[2] * quat[2] + quat[3] * quat[3]);
  for (int k = 0; k < 4; ++k) g.q[k] = quat[k] / g.qnorm;
  quat_to_rot(g.q, g.Rq);
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) g.M[3 * i + j] = g.Rq[3 * i + j] * scale[j];
  T Sigma[9], WS[9];
  matmul3_bt(g.M, g.M, Sigma);
  matmul3(g.W, Sigma, WS);
  matmul3_bt(WS, g.W, g.Sc);

  const T x = g.p[0], y = g.p[1], rz = T(1) / g.p[2];
  const T fx = cam.fx, fy = cam.fy;
  const T lim_x_pos = (cam.width - 0.5 - cam.cx) / cam.fx + 0.15 * cam.width / cam.fx;
  const T lim_x_neg = (cam.cx + 0.5) / cam.fx + 0.15 * cam.width / cam.fx;
  const T lim_y_pos = (cam.height - 0.5 - cam.cy) / cam.fy + 0.15 * cam.height / cam.fy;
  const T lim_y_neg = (cam.cy + 0.5) / cam.fy + 0.15 * cam.height / cam.fy;
  const T xz = x * rz, yz = y * rz;
  g.free_x = xz >= -lim_x_neg && xz <= lim_x_pos;
  g.free_y = yz >= -lim_y_neg && yz <= lim_y_pos;
  g.tx = std::min(std::max(xz, -lim_x_neg), lim_x_pos);
  g.ty = std::min(std::max(yz, -lim_y_neg), lim_y_pos);
  g.J[0] = fx * rz; g.J[1] = 0; g.J[2] = -fx * g.tx * rz;
  g.J[3] = 0; g.J[4] = fy * rz; g.J[5] = -fy * g.ty * rz;

  T JS[6];  // J Sc, [2, 3]
  for (int i = 0; i < 2; ++i)
    for (int j = 0; j < 3; ++j)
      JS[3 * i + j] = g.J[3 * i] * g.Sc[j] + g.J[3 * i + 1] * g.Sc[3 + j] + g.J[3 * i + 2] * g.Sc[6 + j];
  const T eps = static_cast<T>(cam.eps2d);
  g.cov[0] = JS[0] * g.J[0] + JS[1] * g.J[1] + JS[2] * g.J[2] + eps;
  g.cov[1] = JS[0] * g.J[3] + JS[1] * g.J[4] + JS[2] * g.J[5];
  g.cov[2] = JS[3] * g.J[3] + JS[4] * g.J[4] + JS[5] * g.J[5] + eps;
  return true;
}

}  // namespace

template <typename T>
void project_forward(const T* means, const T* quats, const T* scales, const T* opacities, int64_t n,
                     const Camera& cam, const Projected<T>& out) {
#pragma omp parallel for schedule(static) if (n >= PARALLEL_MIN)
  for (int64_t i = 0; i < n; ++i) {
    int32_t* rect = out.rect + 4 * i;
    rect[0] = rect[1] = 0;
    rect[2] = rect[3] = -1;
    out.xy[2 * i] = out.xy[2 * i + 1] = 0;
    out.conic[3 * i] = out.conic[3 * i + 1] = out.conic[3 * i + 2] = 0;
    out.z[i] = 0;
    Geometry<T> g;
    if (!geometry(means + 3 * i, quats + 4 * i, scales + 3 * i, cam, g)) continue;
    const T a = g.cov[0], b = g.cov[1], c = g.cov[2];
    const T det = a * c - b * b;
    const T opacity = opacities[i];
    if (!(det > 0) || !(opacity * 255 >= 1)) continue;
    const T u = static_cast<T>(cam.fx) * g.p[0] / g.p[2] + static_cast<T>(cam.cx);
    const T v = static_cast<T>(cam.fy) * g.p[1] / g.p[2] + static_cast<T>(cam.cy);
    // Beyond this box opacity * exp(-sigma) < 1/255, so the box only saves work: it is not a cut-off.
    const T extent = std::sqrt(2 * std::log(opacity * 255));
    const T rx = extent * std::sqrt(a), ry = extent * std::sqrt(c);
    const T x0 = std::floor(u - rx), x1 = std::ceil(u + rx), y0 = std::floor(v - ry), y1 = std::ceil(v + ry);
    if (!(x1 >= 0 && y1 >= 0 && x0 <= cam.width - 1 && y0 <= cam.height - 1)) continue;
    rect[0] = static_cast<int32_t>(std::max<T>(x0, 0));
    rect[1] = static_cast<int32_t>(std::max<T>(y0, 0));
    rect[2] = static_cast<int32_t>(std::min<T>(x1, cam.width - 1));
    rect[3] = static_cast<int32_t>(std::min<T>(y1, cam.height - 1));
    out.xy[2 * i] = u;
    out.xy[2 * i + 1] = v;
    out.conic[3 * i] = c / det;
    out.conic[3 * i + 1] = -b / det;
    out.conic[3 * i + 2] = a / det;
    out.z[i] = g.p[2];
  }
}

template <typename T>
void project_backward(const T* means, const T* quats, const T* scales, const Projected<T>& proj,
                      const T* grad2d, int64_t n, const Camera& cam, T* g_means, T* g_quats, T* g_scales,
                      T* g_opacities, T* g_colors) {
#pragma omp parallel for schedule(static) if (n >= PARALLEL_MIN)
  for (int64_t i = 0; i < n; ++i) {
    const T* v2 = grad2d + GRAD_2D * i;  // u, v, conic a, b, c, opacity, r, g, b, z
    T* gm = g_means + 3 * i;
    T* gq = g_quats + 4 * i;
    T* gs = g_scales + 3 * i;
    for (int k = 0; k < 3; ++k) gm[k] = gs[k] = 0;
    for (int k = 0; k < 4; ++k) gq[k] = 0;
    g_opacities[i] = v2[5];
    for (int k = 0; k < 3; ++k) g_colors[3 * i + k] = v2[6 + k];
    const int32_t* rect = proj.rect + 4 * i;
    Geometry<T> g;
    if (rect[2] < rect[0] || !geometry(means + 3 * i, quats + 4 * i, scales + 3 * i, cam, g)) continue;

    // conic = cov^-1: dL/dcov = -conic G conic, with G the gradient of the symmetric conic matrix.
    const T* cn = proj.conic + 3 * i;
    const T G00 = v2[2], G01 = v2[3] / 2, G11 = v2[4];
    const T A00 = cn[0] * G00 + cn[1] * G01, A01 = cn[0] * G01 + cn[1] * G11;  // conic G
    const T A10 = cn[1] * G00 + cn[2] * G01, A11 = cn[1] * G01 + cn[2] * G11;
    const T H[4] = {-(A00 * cn[0] + A01 * cn[1]), -(A00 * cn[1] + A01 * cn[2]),
                    -(A10 * cn[0] + A11 * cn[1]), -(A10 * cn[1] + A11 * cn[2])};  // [2, 2] dL/dcov

    // cov = J Sc J^T: dL/dSc = J^T H J, dL/dJ = 2 H J Sc.
    T HJ[6];
    for (int r = 0; r < 2; ++r)
      for (int j = 0; j < 3; ++j) HJ[3 * r + j] = H[2 * r] * g.J[j] + H[2 * r + 1] * g.J[3 + j];
    T gSc[9];
    for (int a = 0; a < 3; ++a)
      for (int b = 0; b < 3; ++b) gSc[3 * a + b] = g.J[a] * HJ[b] + g.J[3 + a] * HJ[3 + b];
    T gJ[6];
    for (int r = 0; r < 2; ++r)
      for (int j = 0; j < 3; ++j)
        gJ[3 * r + j] = 2 * (HJ[3 * r] * g.Sc[j] + HJ[3 * r + 1] * g.Sc[3 + j] + HJ[3 * r + 2] * g.Sc[6 + j]);

    // Sc = W Sigma W^T, Sigma = M M^T, M = Rq diag(s).
    T tmp[9], gSigma[9], gM[9];
    matmul3_at(g.W, gSc, tmp);
    matmul3(tmp, g.W, gSigma);
    matmul3(gSigma, g.M, gM);
    T gR[9];
    for (int a = 0; a < 3; ++a)
      for (int b = 0; b < 3; ++b) {
        gM[3 * a + b] *= 2;
        gR[3 * a + b] = gM[3 * a + b] * scales[3 * i + b];
        gs[b] += gM[3 * a + b] * g.Rq[3 * a + b];
      }
    const T w = g.q[0], x = g.q[1], y = g.q[2], z = g.q[3];
    const T gqn[4] = {
        2 * (-z * gR[1] + y * gR[2] + z * gR[3] - x * gR[5] - y * gR[6] + x * gR[7]),
        2 * (y * gR[1] + z * gR[2] + y * gR[3] - 2 * x * gR[4] - w * gR[5] + z * gR[6] + w * gR[7] - 2 * x * gR[8]),
        2 * (-2 * y * gR[0] + x * gR[1] + w * gR[2] + x * gR[3] + z * gR[5] - w * gR[6] + z * gR[7] - 2 * y * gR[8]),
        2 * (-2 * z * gR[0] - w * gR[1] + x * gR[2] + w * gR[3] - 2 * z * gR[4] + y * gR[5] + x * gR[6] + y * gR[7])};
    const T dot = w * gqn[0] + x * gqn[1] + y * gqn[2] + z * gqn[3];
    for (int k = 0; k < 4; ++k) gq[k] = (gqn[k] - g.q[k] * dot) / g.qnorm;

    // View-space mean: through the pixel position, the Jacobian and the depth output.
    const T fx = cam.fx, fy = cam.fy, px = g.p[0], py = g.p[1], rz = T(1) / g.p[2], rz2 = rz * rz;
    const T gu = v2[0], gv = v2[1];
    T gp[3] = {gu * fx * rz, gv * fy * rz, -(gu * fx * px + gv * fy * py) * rz2 + v2[9]};
    gp[2] += -fx * rz2 * gJ[0] - fy * rz2 * gJ[4];
    // J02 = -fx tx / z with tx = clamp(x / z); J12 likewise.
    gp[2] += gJ[2] * fx * g.tx * rz2 + gJ[5] * fy * g.ty * rz2;
    if (g.free_x) {
      gp[0] += -gJ[2] * fx * rz2;
      gp[2] += gJ[2] * fx * px * rz2 * rz;
    }
    if (g.free_y) {
      gp[1] += -gJ[5] * fy * rz2;
      gp[2] += gJ[5] * fy * py * rz2 * rz;
    }
    for (int k = 0; k < 3; ++k) gm[k] = g.W[k] * gp[0] + g.W[3 + k] * gp[1] + g.W[6 + k] * gp[2];
  }
}

template void project_forward<float>(const float*, const float*, const float*, const float*, int64_t,
                                     const Camera&, const Projected<float>&);
template void project_forward<double>(const double*, const double*, const double*, const double*, int64_t,
                                      const Camera&, const Projected<double>&);
template void project_backward<float>(const float*, const float*, const float*, const Projected<float>&,
                                      const float*, int64_t, const Camera&, float*, float*, float*, float*,
                                      float*);
template void project_backward<double>(const double*, const double*, const double*, const Projected<double>&,
                                       const double*, int64_t, const Camera&, double*, double*, double*,
                                       double*, double*);

}  // namespace giga
