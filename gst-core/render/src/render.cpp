#include "dtt/render.hpp"

#include <GL/gl.h>
#include <GL/osmesa.h>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <vector>

namespace dtt {

struct Renderer::Impl {
  OSMesaContext ctx = nullptr;
  // The colour buffer OSMesa draws into, buffer_w x buffer_h, which only grows (by powers of
  // two): OSMesa keeps a framebuffer for every size it is made current with until the process
  // ends, so rendering crops of ever new sizes (pose refinement does) would grow without bound.
  std::vector<uint8_t> buffer;
  int buffer_w = 0, buffer_h = 0;
  std::vector<float> depth;
  std::vector<cv::Vec3f> shaded;  // per-vertex colour after shading, for the current view

  ~Impl() {
    if (ctx) OSMesaDestroyContext(ctx);
  }
};

Renderer::Renderer() : impl_(std::make_unique<Impl>()) {}
Renderer::~Renderer() = default;

namespace {

constexpr float kAmbient = 0.35f;  // share of the colour lit regardless of the surface's angle
constexpr float kGrey = 0.7f;      // colour of meshes without vertex colours

// OpenGL projection (column-major) for a pinhole camera whose pixel centres sit at integer image
// coordinates; rows come out bottom-up, as OpenGL stores them.
void projection(const Camera& c, double n, double f, double out[16]) {
  const double W = c.width, H = c.height;
  const double cx = c.cx + 0.5, cy = c.cy + 0.5;
  for (int i = 0; i < 16; ++i) out[i] = 0;
  out[0] = 2 * c.fx / W;
  out[5] = 2 * c.fy / H;
  out[8] = 1 - 2 * cx / W;
  out[9] = 2 * cy / H - 1;
  out[10] = -(f + n) / (f - n);
  out[11] = -1;
  out[14] = -2 * f * n / (f - n);
}

// Model->camera pose in OpenCV axes to an OpenGL modelview (y and z flipped), column-major.
void modelview(const Pose& p, double out[16]) {
  const double flip[3] = {1, -1, -1};
  for (int i = 0; i < 16; ++i) out[i] = 0;
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) out[c * 4 + r] = flip[r] * p.R(r, c);
    out[12 + r] = flip[r] * p.t[r];
  }
  out[15] = 1;
}

}  // namespace

RenderedView Renderer::render(const Mesh& mesh, const Pose& pose, const Camera& cam) {
  if (!cam.valid || !(cam.fx > 0) || !(cam.fy > 0)) throw std::invalid_argument("render: invalid camera intrinsics");
  if (cam.width <= 0 || cam.height <= 0 || cam.width > 8192 || cam.height > 8192)
    throw std::invalid_argument("render: the camera needs an image size of 1..8192 pixels");
  if (mesh.indices.empty()) throw std::invalid_argument("render: empty mesh");
  const double radius = mesh.radius();
  const double tz = pose.t[2];
  if (!(tz + radius > 0)) throw std::invalid_argument("render: the object lies behind the camera");
  Impl& d = *impl_;
  if (!d.ctx) {
    d.ctx = OSMesaCreateContextExt(OSMESA_RGBA, 24, 0, 0, nullptr);
    if (!d.ctx) throw std::runtime_error("render: cannot create an OSMesa context");
  }
  const int W = cam.width, H = cam.height;
  if (W > d.buffer_w || H > d.buffer_h) {
    auto grown = [](int have, int need) {
      int s = std::max(have, 64);
      while (s < need) s *= 2;
      return s;
    };
    d.buffer_w = grown(d.buffer_w, W);
    d.buffer_h = grown(d.buffer_h, H);
    d.buffer.assign(static_cast<size_t>(d.buffer_w) * d.buffer_h * 4, 0);
  }
  if (!OSMesaMakeCurrent(d.ctx, d.buffer.data(), GL_UNSIGNED_BYTE, d.buffer_w, d.buffer_h))
    throw std::runtime_error("render: OSMesaMakeCurrent failed");

  // Depth range just around the bounding sphere keeps the depth buffer precise.
  const double n = std::max(tz - radius - 1.0, std::max(1e-3, 1e-3 * (tz + radius)));
  const double f = tz + radius + 1.0;
  double P[16], MV[16];
  projection(cam, n, f, P);
  modelview(pose, MV);

  // The image is the buffer's first W x H pixels (its bottom rows, OSMesa's rows going up).
  glViewport(0, 0, W, H);
  glScissor(0, 0, W, H);
  glEnable(GL_SCISSOR_TEST);  // clears only those
  glClearColor(0, 0, 0, 0);
  glClearDepth(1.0);
  glClear(GL_COLOR_BUFFER_BIT | GL_DEPTH_BUFFER_BIT);
  glEnable(GL_DEPTH_TEST);
  glDepthFunc(GL_LESS);
  glDisable(GL_CULL_FACE);
  glShadeModel(GL_SMOOTH);

  // Lambert shading with a directional light at the camera, computed per vertex here rather than
  // with OpenGL lighting so that meshes whose winding disagrees with their normals shade right.
  glDisable(GL_LIGHTING);
  const size_t nv = mesh.vertices.size();
  d.shaded.resize(nv);
  const cv::Vec3d rz(pose.R(2, 0), pose.R(2, 1), pose.R(2, 2));  // camera z axis in model coordinates
  for (size_t i = 0; i < nv; ++i) {
    const cv::Vec3f& n = mesh.normals[i];
    const float lambert = static_cast<float>(std::fabs(rz[0] * n[0] + rz[1] * n[1] + rz[2] * n[2]));
    const float k = kAmbient + (1 - kAmbient) * lambert;
    d.shaded[i] = (mesh.hasColours() ? mesh.colours[i] : cv::Vec3f(kGrey, kGrey, kGrey)) * k;
  }

  glMatrixMode(GL_PROJECTION);
  glLoadMatrixd(P);
  glMatrixMode(GL_MODELVIEW);
  glLoadMatrixd(MV);

  glEnableClientState(GL_VERTEX_ARRAY);
  glEnableClientState(GL_COLOR_ARRAY);
  glVertexPointer(3, GL_FLOAT, 0, mesh.vertices.data());
  glColorPointer(3, GL_FLOAT, 0, d.shaded.data());
  glDrawElements(GL_TRIANGLES, static_cast<GLsizei>(mesh.indices.size()), GL_UNSIGNED_INT, mesh.indices.data());
  glDisableClientState(GL_VERTEX_ARRAY);
  glDisableClientState(GL_COLOR_ARRAY);

  d.depth.resize(static_cast<size_t>(W) * H);
  glPixelStorei(GL_PACK_ALIGNMENT, 1);
  glReadPixels(0, 0, W, H, GL_DEPTH_COMPONENT, GL_FLOAT, d.depth.data());
  glFinish();
  if (glGetError() != GL_NO_ERROR) throw std::runtime_error("render: OpenGL reported an error");

  RenderedView out;
  const cv::Mat rgba(H, W, CV_8UC4, d.buffer.data(), static_cast<size_t>(d.buffer_w) * 4);
  cv::Mat flipped;
  cv::flip(rgba, flipped, 0);
  cv::cvtColor(flipped, out.colour, cv::COLOR_RGBA2BGR);
  out.depth.create(H, W, CV_32F);
  out.mask.create(H, W, CV_8U);
  for (int r = 0; r < H; ++r) {
    const float* src = d.depth.data() + static_cast<size_t>(H - 1 - r) * W;
    float* z = out.depth.ptr<float>(r);
    uint8_t* m = out.mask.ptr<uint8_t>(r);
    for (int c = 0; c < W; ++c) {
      const double zb = src[c];
      if (zb >= 1.0) {
        z[c] = 0;
        m[c] = 0;
      } else {
        const double ndc = 2 * zb - 1;
        z[c] = static_cast<float>(2 * f * n / (f + n - ndc * (f - n)));
        m[c] = 255;
      }
    }
  }
  return out;
}

}  // namespace dtt
