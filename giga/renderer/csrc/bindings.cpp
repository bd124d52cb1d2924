// Torch entry points of the CPU rasteriser: forward returns the images plus the state the backward
// needs (gsplat style: explicit tensors, no hidden globals). Shapes are checked in Python first.
#include <torch/extension.h>

#include "rasterize.h"

namespace {

using giga::Camera;
using giga::Projected;

Camera make_camera(const torch::Tensor& viewmat, double fx, double fy, double cx, double cy, int64_t width,
                   int64_t height, double near_plane, double eps2d) {
  TORCH_CHECK(viewmat.sizes() == torch::IntArrayRef({4, 4}), "viewmat must be [4, 4]");
  const auto v = viewmat.to(torch::kFloat64).contiguous();
  const double* m = v.data_ptr<double>();
  Camera cam;
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) cam.R[3 * r + c] = m[4 * r + c];
    cam.t[r] = m[4 * r + 3];
  }
  cam.fx = fx, cam.fy = fy, cam.cx = cx, cam.cy = cy;
  cam.width = static_cast<int>(width), cam.height = static_cast<int>(height);
  cam.near_plane = near_plane, cam.eps2d = eps2d;
  return cam;
}

template <typename T>
Projected<T> view(torch::Tensor& xy, torch::Tensor& conic, torch::Tensor& z, torch::Tensor& rect) {
  return {xy.data_ptr<T>(), conic.data_ptr<T>(), z.data_ptr<T>(), rect.data_ptr<int32_t>()};
}

torch::Tensor from_vector(const std::vector<int32_t>& v) {
  auto t = torch::empty({static_cast<int64_t>(v.size())}, torch::kInt32);
  std::copy(v.begin(), v.end(), t.data_ptr<int32_t>());
  return t;
}

// Returns color [H, W, 3], depth [H, W], alpha [H, W], then the state: xy [N, 2], conic [N, 3],
// z [N], rect [N, 4] int32, tile offsets [tiles + 1] int32, tile ids [M] int32, final T [H, W],
// per-pixel end of the contributing list [H, W] int32.
std::vector<torch::Tensor> forward(torch::Tensor means, torch::Tensor quats, torch::Tensor scales,
                                   torch::Tensor opacities, torch::Tensor colors, torch::Tensor viewmat,
                                   torch::Tensor background, double fx, double fy, double cx, double cy,
                                   int64_t width, int64_t height, double near_plane, double eps2d) {
  const Camera cam = make_camera(viewmat, fx, fy, cx, cy, width, height, near_plane, eps2d);
  const int64_t n = means.size(0);
  const auto opts = means.options();
  auto xy = torch::empty({n, 2}, opts), conic = torch::empty({n, 3}, opts), z = torch::empty({n}, opts);
  auto rect = torch::empty({n, 4}, opts.dtype(torch::kInt32));
  auto color = torch::empty({height, width, 3}, opts), depth = torch::empty({height, width}, opts);
  auto alpha = torch::empty({height, width}, opts), t_final = torch::empty({height, width}, opts);
  auto last = torch::empty({height, width}, opts.dtype(torch::kInt32));
  torch::Tensor offsets, ids;
  AT_DISPATCH_FLOATING_TYPES(means.scalar_type(), "giga_rasterize_forward", [&] {
    const Projected<scalar_t> proj = view<scalar_t>(xy, conic, z, rect);
    giga::project_forward<scalar_t>(means.data_ptr<scalar_t>(), quats.data_ptr<scalar_t>(),
                                    scales.data_ptr<scalar_t>(), opacities.data_ptr<scalar_t>(), n, cam, proj);
    std::vector<int32_t> offs, tile_ids;
    giga::bin_tiles<scalar_t>(proj, n, cam, offs, tile_ids);
    offsets = from_vector(offs);
    ids = from_vector(tile_ids);
    giga::composite_forward<scalar_t>(proj, opacities.data_ptr<scalar_t>(), colors.data_ptr<scalar_t>(),
                                      background.data_ptr<scalar_t>(), cam, offsets.data_ptr<int32_t>(),
                                      ids.data_ptr<int32_t>(), color.data_ptr<scalar_t>(),
                                      depth.data_ptr<scalar_t>(), alpha.data_ptr<scalar_t>(),
                                      t_final.data_ptr<scalar_t>(), last.data_ptr<int32_t>());
  });
  return {color, depth, alpha, xy, conic, z, rect, offsets, ids, t_final, last};
}

// Returns the gradients of means, quats, scales, opacities and colors.
std::vector<torch::Tensor> backward(torch::Tensor means, torch::Tensor quats, torch::Tensor scales,
                                    torch::Tensor opacities, torch::Tensor colors, torch::Tensor viewmat,
                                    torch::Tensor background, double fx, double fy, double cx, double cy,
                                    int64_t width, int64_t height, double near_plane, double eps2d,
                                    torch::Tensor xy, torch::Tensor conic, torch::Tensor z, torch::Tensor rect,
                                    torch::Tensor offsets, torch::Tensor ids, torch::Tensor t_final,
                                    torch::Tensor last, torch::Tensor g_color, torch::Tensor g_depth,
                                    torch::Tensor g_alpha) {
  const Camera cam = make_camera(viewmat, fx, fy, cx, cy, width, height, near_plane, eps2d);
  const int64_t n = means.size(0);
  auto grad2d = torch::empty({n, giga::GRAD_2D}, means.options());
  auto g_means = torch::empty_like(means), g_quats = torch::empty_like(quats);
  auto g_scales = torch::empty_like(scales), g_opacities = torch::empty_like(opacities);
  auto g_colors = torch::empty_like(colors);
  g_color = g_color.contiguous(), g_depth = g_depth.contiguous(), g_alpha = g_alpha.contiguous();
  AT_DISPATCH_FLOATING_TYPES(means.scalar_type(), "giga_rasterize_backward", [&] {
    const Projected<scalar_t> proj = view<scalar_t>(xy, conic, z, rect);
    giga::composite_backward<scalar_t>(
        proj, opacities.data_ptr<scalar_t>(), colors.data_ptr<scalar_t>(), background.data_ptr<scalar_t>(), cam,
        offsets.data_ptr<int32_t>(), ids.data_ptr<int32_t>(), t_final.data_ptr<scalar_t>(),
        last.data_ptr<int32_t>(), g_color.data_ptr<scalar_t>(), g_depth.data_ptr<scalar_t>(),
        g_alpha.data_ptr<scalar_t>(), n, grad2d.data_ptr<scalar_t>());
    giga::project_backward<scalar_t>(means.data_ptr<scalar_t>(), quats.data_ptr<scalar_t>(),
                                     scales.data_ptr<scalar_t>(), proj, grad2d.data_ptr<scalar_t>(), n, cam,
                                     g_means.data_ptr<scalar_t>(), g_quats.data_ptr<scalar_t>(),
                                     g_scales.data_ptr<scalar_t>(), g_opacities.data_ptr<scalar_t>(),
                                     g_colors.data_ptr<scalar_t>());
  });
  return {g_means, g_quats, g_scales, g_opacities, g_colors};
}

}  // namespace

PYBIND11_MODULE(TORCH_EXTENSION_NAME, m) {
  m.def("forward", &forward, "giga CPU rasteriser: forward");
  m.def("backward", &backward, "giga CPU rasteriser: backward");
}
