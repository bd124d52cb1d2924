// Stages 2 and 3 and the backward of 3: tile lists in depth order, then per-tile compositing.
//
// A tile is 16 x 16 pixels; each Gaussian visits only the rows of its box, and a row is always all
// 16 columns, one SIMD vector (columns outside the box get alpha < 1/255 and are skipped by the
// same rule as everywhere else).
#include <omp.h>

#include <algorithm>
#include <numeric>

#include "rasterize.h"

namespace giga {

template <typename T>
void bin_tiles(const Projected<T>& proj, int64_t n, const Camera& cam, std::vector<int32_t>& offsets,
               std::vector<int32_t>& ids) {
  std::vector<int32_t> order;
  order.reserve(n);
  for (int32_t i = 0; i < n; ++i)
    if (proj.rect[4 * i + 2] >= proj.rect[4 * i]) order.push_back(i);
  std::sort(order.begin(), order.end(), [&](int32_t a, int32_t b) {
    return proj.z[a] < proj.z[b] || (proj.z[a] == proj.z[b] && a < b);
  });
  const int tiles_x = cam.tiles_x();
  offsets.assign(static_cast<size_t>(tiles_x) * cam.tiles_y() + 1, 0);
  for (int32_t i : order) {
    const int32_t* r = proj.rect + 4 * i;
    for (int ty = r[1] / TILE; ty <= r[3] / TILE; ++ty)
      for (int tx = r[0] / TILE; tx <= r[2] / TILE; ++tx) ++offsets[ty * tiles_x + tx + 1];
  }
  std::partial_sum(offsets.begin(), offsets.end(), offsets.begin());
  ids.resize(offsets.back());
  std::vector<int32_t> cursor(offsets.begin(), offsets.end() - 1);
  for (int32_t i : order) {
    const int32_t* r = proj.rect + 4 * i;
    for (int ty = r[1] / TILE; ty <= r[3] / TILE; ++ty)
      for (int tx = r[0] / TILE; tx <= r[2] / TILE; ++tx) ids[cursor[ty * tiles_x + tx]++] = i;
  }
}

namespace {

// A tile row is STRIPS GCC vectors of LANES pixels, so that compositing is explicit SIMD without
// -ffast-math. LANES is the CPU's own width: GCC splits a wider vector lane by lane for
// comparisons and selects, which turns the kernels scalar. Masks are -1 (true) or 0 per lane.
#ifdef __AVX512F__
constexpr int LANES = 16;
#else
constexpr int LANES = 8;
#endif
constexpr int STRIPS = TILE / LANES;
static_assert(TILE % LANES == 0, "a tile row must be whole vectors");

template <typename T>
struct Simd;

template <>
struct Simd<float> {
  typedef float Row __attribute__((vector_size(LANES * sizeof(float))));
  typedef int32_t Mask __attribute__((vector_size(LANES * sizeof(float))));
  // exp(x) for x <= 0: Cephes' polynomial, branch free; about 1 ulp.
  static Row exp_neg(Row x) {
    x = x < -87.0f ? Row{} - 87.0f : x;
    const Row y = x * 1.44269504088896341f + 0.5f;
    Mask n = __builtin_convertvector(y, Mask);  // truncates towards zero ...
    n += __builtin_convertvector(n, Row) > y;   // ... so step down where that rounded up: floor
    const Row fn = __builtin_convertvector(n, Row);
    const Row r = x - fn * 0.693359375f + fn * 2.12194440e-4f;
    Row p = r * 1.9875691500e-4f + 1.3981999507e-3f;
    p = p * r + 8.3334519073e-3f;
    p = p * r + 4.1665795894e-2f;
    p = p * r + 1.6666665459e-1f;
    p = p * r + 5.0000001201e-1f;
    return (p * r * r + r + 1.0f) * reinterpret_cast<Row>((n + 127) << 23);
  }
};

template <>
struct Simd<double> {  // for gradcheck: plain std::exp per lane
  typedef double Row __attribute__((vector_size(LANES * sizeof(double))));
  typedef int64_t Mask __attribute__((vector_size(LANES * sizeof(double))));
  static Row exp_neg(Row x) {
    for (int c = 0; c < LANES; ++c) x[c] = std::exp(x[c]);
    return x;
  }
};

template <typename V>
inline auto lane_sum(const V& v) {
  auto s = v[0];
  for (int c = 1; c < LANES; ++c) s += v[c];
  return s;
}

// One Gaussian's parameters at compositing time.
template <typename T>
struct Splat {
  T u, v, ca, cb, cc, opacity, r, g, b, z;
  int row0, row1;  // rows of the tile (0..15) inside the Gaussian's box
};

template <typename T>
inline Splat<T> splat(const Projected<T>& proj, const T* opacities, const T* colors, int32_t i, int y_base) {
  const int32_t* rect = proj.rect + 4 * i;
  return {proj.xy[2 * i], proj.xy[2 * i + 1], proj.conic[3 * i], proj.conic[3 * i + 1], proj.conic[3 * i + 2],
          opacities[i], colors[3 * i], colors[3 * i + 1], colors[3 * i + 2], proj.z[i],
          std::max(rect[1] - y_base, 0), std::min(rect[3] - y_base, TILE - 1)};
}


// A Gaussian's unclamped alpha over one strip (dx: [LANES] offsets u - x, dy: v - y), with sigma and
// exp(-sigma) for the backward.
template <typename T>
inline typename Simd<T>::Row row_alpha(const Splat<T>& s, const typename Simd<T>::Row& dx, T dy,
                                       typename Simd<T>::Row& sigma, typename Simd<T>::Row& vis) {
  sigma = T(0.5) * (s.ca * dx * dx + s.cc * dy * dy) + s.cb * dy * dx;
  vis = Simd<T>::exp_neg(-sigma);
  return vis * s.opacity;
}

}  // namespace

template <typename T>
void composite_forward(const Projected<T>& proj, const T* opacities, const T* colors, const T* background,
                       const Camera& cam, const int32_t* offsets, const int32_t* ids, T* color, T* depth,
                       T* alpha, T* t_final, int32_t* last) {
  using Row = typename Simd<T>::Row;
  using Mask = typename Simd<T>::Mask;
  const int tiles_x = cam.tiles_x(), n_tiles = tiles_x * cam.tiles_y();
  const Row zero = {}, a_max = zero + T(ALPHA_MAX);
#pragma omp parallel for schedule(dynamic, 1) if (offsets[n_tiles] >= PARALLEL_MIN)
  for (int tile = 0; tile < n_tiles; ++tile) {
    const int x_base = (tile % tiles_x) * TILE, y_base = (tile / tiles_x) * TILE;
    // Strip j = r * STRIPS + h holds pixels x_base + h * LANES + (0 .. LANES - 1) of row r.
    constexpr int N = TILE * STRIPS;
    Row xs[STRIPS], Tr[N], C0[N], C1[N], C2[N], D[N];
    Mask live[N], end[N];  // live: inside the image and not stopped yet
    Mask inside_x[STRIPS];
    for (int h = 0; h < STRIPS; ++h)
      for (int c = 0; c < LANES; ++c) {
        const int x = x_base + h * LANES + c;
        xs[h][c] = x, inside_x[h][c] = x < cam.width ? -1 : 0;
      }
    int n_live = 0;
    for (int r = 0; r < TILE; ++r)
      for (int h = 0; h < STRIPS; ++h) {
        const int j = r * STRIPS + h;
        Tr[j] = zero + 1, C0[j] = C1[j] = C2[j] = D[j] = zero, end[j] = Mask{};
        live[j] = y_base + r < cam.height ? inside_x[h] : Mask{};
        n_live -= lane_sum(live[j]);
      }
    for (int k = offsets[tile]; k < offsets[tile + 1] && n_live > 0; ++k) {
      const Splat<T> s = splat(proj, opacities, colors, ids[k], y_base);
      Row dx[STRIPS];
      for (int h = 0; h < STRIPS; ++h) dx[h] = s.u - xs[h];
      Mask n_stopped = {};
      for (int r = s.row0; r <= s.row1; ++r) {
        const T dy = s.v - (y_base + r);
        for (int h = 0; h < STRIPS; ++h) {
          const int j = r * STRIPS + h;
          Row sigma, vis;
          Row a = row_alpha(s, dx[h], dy, sigma, vis);
          a = a < a_max ? a : a_max;
          const Row next = Tr[j] * (1 - a);
          const Mask ok = live[j] & (sigma >= 0) & (a >= T(ALPHA_MIN));
          const Mask stop = ok & (next < T(T_MIN));  // stop before this Gaussian
          const Mask use = ok & ~stop;
          const Row w = use ? a * Tr[j] : zero;
          C0[j] += w * s.r, C1[j] += w * s.g, C2[j] += w * s.b, D[j] += w * s.z;
          Tr[j] = use ? next : Tr[j];
          end[j] = use ? Mask{} + (k + 1) : end[j];
          live[j] &= ~stop;
          n_stopped -= stop;
        }
      }
      n_live -= lane_sum(n_stopped);
    }
    for (int r = 0; r < TILE; ++r)
      for (int c = 0; c < TILE; ++c) {
        const int x = x_base + c, y = y_base + r;
        if (x >= cam.width || y >= cam.height) continue;
        const int64_t q = static_cast<int64_t>(y) * cam.width + x;
        const int j = r * STRIPS + c / LANES, l = c % LANES;
        color[3 * q] = C0[j][l] + Tr[j][l] * background[0];
        color[3 * q + 1] = C1[j][l] + Tr[j][l] * background[1];
        color[3 * q + 2] = C2[j][l] + Tr[j][l] * background[2];
        depth[q] = D[j][l];
        alpha[q] = 1 - Tr[j][l];
        t_final[q] = Tr[j][l];
        last[q] = static_cast<int32_t>(end[j][l]);
      }
  }
}

template <typename T>
void composite_backward(const Projected<T>& proj, const T* opacities, const T* colors, const T* background,
                        const Camera& cam, const int32_t* offsets, const int32_t* ids, const T* t_final,
                        const int32_t* last, const T* g_color, const T* g_depth, const T* g_alpha, int64_t n,
                        T* grad2d) {
  using Row = typename Simd<T>::Row;
  using Mask = typename Simd<T>::Mask;
  const int tiles_x = cam.tiles_x(), n_tiles = tiles_x * cam.tiles_y();
  const Row zero = {}, a_max = zero + T(ALPHA_MAX);
  const int n_threads = offsets[n_tiles] >= PARALLEL_MIN ? omp_get_max_threads() : 1;
  // One gradient buffer per thread (tiles share Gaussians), summed at the end.
  std::vector<T> buffers(static_cast<size_t>(n_threads) * n * GRAD_2D, T(0));
#pragma omp parallel num_threads(n_threads)
  {
    T* buf = buffers.data() + static_cast<size_t>(omp_get_thread_num()) * n * GRAD_2D;
#pragma omp for schedule(dynamic, 1)
    for (int tile = 0; tile < n_tiles; ++tile) {
      const int x_base = (tile % tiles_x) * TILE, y_base = (tile / tiles_x) * TILE;
      // Per pixel: transmittance in front of the current Gaussian, the output gradients and
      // Q = dL/d(what lies behind it): sum_ch gC_ch (colour behind) + gD (depth behind) - gA T_final.
      constexpr int N = TILE * STRIPS;  // strip j = r * STRIPS + h, as in the forward
      Row xs[STRIPS], Tr[N], Q[N], gC0[N], gC1[N], gC2[N], gD[N];
      Mask end[N];
      int k_end = offsets[tile];
      for (int h = 0; h < STRIPS; ++h)
        for (int c = 0; c < LANES; ++c) xs[h][c] = x_base + h * LANES + c;
      for (int r = 0; r < TILE; ++r)
        for (int c = 0; c < TILE; ++c) {
          const int x = x_base + c, y = y_base + r;
          const int j = r * STRIPS + c / LANES, l = c % LANES;
          if (x >= cam.width || y >= cam.height) {
            Tr[j][l] = 1, Q[j][l] = gC0[j][l] = gC1[j][l] = gC2[j][l] = gD[j][l] = 0, end[j][l] = 0;
            continue;
          }
          const int64_t q = static_cast<int64_t>(y) * cam.width + x;
          Tr[j][l] = t_final[q];
          gC0[j][l] = g_color[3 * q], gC1[j][l] = g_color[3 * q + 1], gC2[j][l] = g_color[3 * q + 2];
          gD[j][l] = g_depth[q];
          Q[j][l] = t_final[q] * (g_color[3 * q] * background[0] + g_color[3 * q + 1] * background[1] +
                                  g_color[3 * q + 2] * background[2] - g_alpha[q]);
          end[j][l] = last[q];
          k_end = std::max(k_end, last[q]);
        }
      for (int k = k_end - 1; k >= offsets[tile]; --k) {
        const int32_t i = ids[k];
        const Splat<T> s = splat(proj, opacities, colors, i, y_base);
        Row dx[STRIPS];
        for (int h = 0; h < STRIPS; ++h) dx[h] = s.u - xs[h];
        Row vu = zero, vv = zero, va = zero, vb = zero, vc = zero, vo = zero, vr = zero, vg = zero, vbl = zero,
            vz = zero;
        for (int r = s.row0; r <= s.row1; ++r) {
          const T dy = s.v - (y_base + r);
          for (int h = 0; h < STRIPS; ++h) {
            const int j = r * STRIPS + h;
            const Row& ddx = dx[h];
            Row sigma, vis;
            const Row raw = row_alpha(s, ddx, dy, sigma, vis);
            const Row a = raw < a_max ? raw : a_max;
            const Mask ok = (k < end[j]) & (sigma >= 0) & (a >= T(ALPHA_MIN));
            const Row ra = 1 / (1 - a);
            const Row t_in = Tr[j] * ra;  // transmittance in front of this Gaussian
            const Row P = gC0[j] * s.r + gC1[j] * s.g + gC2[j] * s.b + gD[j] * s.z;
            const Row dl_da = t_in * P - Q[j] * ra;
            const Row w = ok ? a * t_in : zero;
            vr += w * gC0[j], vg += w * gC1[j], vbl += w * gC2[j], vz += w * gD[j];
            const Mask free = ok & (raw <= a_max);  // the clamp passes no gradient
            const Row dl_ds = free ? -a * dl_da : zero;  // dL/dsigma
            vo += free ? vis * dl_da : zero;
            va += T(0.5) * ddx * ddx * dl_ds;
            vb += dy * ddx * dl_ds;
            vc += T(0.5) * dy * dy * dl_ds;
            vu += dl_ds * (s.ca * ddx + s.cb * dy);
            vv += dl_ds * (s.cb * ddx + s.cc * dy);
            Q[j] += w * P;
            Tr[j] = ok ? t_in : Tr[j];
          }
        }
        T* g = buf + static_cast<size_t>(i) * GRAD_2D;
        g[0] += lane_sum(vu), g[1] += lane_sum(vv), g[2] += lane_sum(va), g[3] += lane_sum(vb);
        g[4] += lane_sum(vc), g[5] += lane_sum(vo), g[6] += lane_sum(vr), g[7] += lane_sum(vg);
        g[8] += lane_sum(vbl), g[9] += lane_sum(vz);
      }
    }
  }
  const int64_t total = n * GRAD_2D;
#pragma omp parallel for schedule(static) if (n >= PARALLEL_MIN)
  for (int64_t j = 0; j < total; ++j) {
    T sum = 0;
    for (int t = 0; t < n_threads; ++t) sum += buffers[static_cast<size_t>(t) * total + j];
    grad2d[j] = sum;
  }
}

#define GIGA_INSTANTIATE(T)                                                                                    \
  template void bin_tiles<T>(const Projected<T>&, int64_t, const Camera&, std::vector<int32_t>&,            \
                             std::vector<int32_t>&);                                                         \
  template void composite_forward<T>(const Projected<T>&, const T*, const T*, const T*, const Camera&,      \
                                     const int32_t*, const int32_t*, T*, T*, T*, T*, int32_t*);              \
  template void composite_backward<T>(const Projected<T>&, const T*, const T*, const T*, const Camera&,     \
                                      const int32_t*, const int32_t*, const T*, const int32_t*, const T*,   \
                                      const T*, const T*, int64_t, T*);
GIGA_INSTANTIATE(float)
GIGA_INSTANTIATE(double)
#undef GIGA_INSTANTIATE

}  // namespace giga
