// IR tile rendering. Everything is drawn straight into the 1920 x 1080 tile in pixel units:
// a brightness layer L, a texture-amplitude layer A (how strongly the fine hive-frame texture
// modulates L: porous caps and pollen a lot, honey and liquid little), a bee-body mask and a wing
// alpha layer. One fused pass composes them; then lens distortion, defocus blur, exposure,
// illumination gradient, vignetting, sensor noise and a JPEG round trip. Only cells and bees
// that touch the tile are drawn. Textures live in the hive frame, so overlapping tiles and
// later scans see the same wax.

#include <opencv2/calib3d.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <array>

#include <Eigen/Geometry>

#include "internal.hpp"
#include "surface.hpp"

namespace combmap::sim::detail {
namespace {

constexpr int kShift = 4;  // sub-pixel bits of OpenCV drawing
constexpr double kFix = 1 << kShift;
constexpr int kLine = cv::LINE_AA;

// Grey levels before exposure, chosen against the Scanning Bee IR tiles: wax walls light,
// open cells dark, caps light, bees mid-grey with dark bands.
constexpr int kWaxLevel = 168, kWoodLevel = 92, kHousingLevel = 48;

struct View {
  Eigen::Vector2d cam;  // true camera position, mm
  double s;             // mm per px
  int W, H;
  Eigen::Vector2d Px(const Eigen::Vector2d& p_mm) const {
    return (p_mm - cam) / s + Eigen::Vector2d(W * 0.5, H * 0.5);
  }
  cv::Point Fix(const Eigen::Vector2d& p_mm) const {
    const Eigen::Vector2d q = Px(p_mm) * kFix;
    return {static_cast<int>(std::lround(q.x())), static_cast<int>(std::lround(q.y()))};
  }
  int FixLen(double mm) const { return std::max(1, static_cast<int>(std::lround(mm / s * kFix))); }
  int PxLen(double mm) const { return std::max(1, static_cast<int>(std::lround(mm / s))); }
};

struct Canvas {
  View v;
  cv::Mat L, A, M, wing;  // CV_8UC1 each
  cv::Mat soft;           // where bees are drawn, legs included: there the image is softened
};

void FillPoly(cv::Mat& img, const std::vector<cv::Point>& pts, int value) {
  const cv::Point* p = pts.data();
  const int n = static_cast<int>(pts.size());
  cv::fillPoly(img, &p, &n, 1, cv::Scalar(value), kLine, kShift);
}

// Shades a rounded hexagon pixel by pixel: `profile(t, ux, uy)` gives the grey level at depth
// t (0 on the outline, 1 at the centre, in units of r_mm) and offset (ux, uy) from the centre
// (units of r_mm, image axes). The outline is anti-aliased over one pixel; `amp` >= 0 also sets
// the texture amplitude. All in float with a fixed operation order, so the bytes are
// reproducible.
template <class Profile>
void ShadeHex(Canvas& cv_, const Eigen::Vector2d& c_mm, double r_mm, double orientation, double corner, int amp,
              Profile profile) {
  const View& v = cv_.v;
  const Eigen::Vector2d c = v.Px(c_mm);
  const float r = static_cast<float>(r_mm / v.s), rc = static_cast<float>(corner) * r, h = r - rc;
  const float reach = h / 0.8660254f + rc + 1.5f;
  const int x0 = std::max(0, static_cast<int>(std::floor(c.x() - reach))), x1 = std::min(cv_.L.cols - 1, static_cast<int>(std::ceil(c.x() + reach)));
  const int y0 = std::max(0, static_cast<int>(std::floor(c.y() - reach))), y1 = std::min(cv_.L.rows - 1, static_cast<int>(std::ceil(c.y() + reach)));
  if (x0 > x1 || y0 > y1) return;
  const float ca = static_cast<float>(std::cos(orientation)), sa = static_cast<float>(std::sin(orientation));
  const float cx = static_cast<float>(c.x()), cy = static_cast<float>(c.y()), inv_r = 1.0f / r;
  const float kx = -0.8660254f, ky = 0.5f, kz = 0.57735027f * h;
  for (int y = y0; y <= y1; ++y) {
    std::uint8_t* L = cv_.L.ptr<std::uint8_t>(y);
    std::uint8_t* A = cv_.A.ptr<std::uint8_t>(y);
    const float dy = static_cast<float>(y) - cy;
    const float span2 = reach * reach - dy * dy;
    if (span2 <= 0) continue;
    const float span = std::sqrt(span2);
    const int xa = std::max(x0, static_cast<int>(std::floor(cx - span))), xb = std::min(x1, static_cast<int>(std::ceil(cx + span)));
    for (int x = xa; x <= xb; ++x) {
      const float dx = static_cast<float>(x) - cx;
      // Local frame with a corner along +x; signed distance to the rounded hexagon (IQ's sdHexagon).
      float px = std::fabs(dx * ca + dy * sa), py = std::fabs(-dx * sa + dy * ca);
      const float d = std::min(kx * px + ky * py, 0.0f);
      px -= 2 * d * kx;
      py -= 2 * d * ky;
      const float qx = px - std::clamp(px, -kz, kz), qy = py - h;
      const float sd = std::copysign(std::sqrt(qx * qx + qy * qy), qy) - rc;
      if (sd >= 0.5f) continue;
      const float cover = std::min(1.0f, 0.5f - sd);
      const float level = profile(std::clamp(-sd * inv_r, 0.0f, 1.0f), dx * inv_r, dy * inv_r);
      L[x] = static_cast<std::uint8_t>(std::clamp(static_cast<int>(L[x] + (level - L[x]) * cover + 0.5f), 0, 255));
      if (amp >= 0) A[x] = static_cast<std::uint8_t>(static_cast<int>(A[x] + (amp - A[x]) * cover + 0.5f));
    }
  }
}

inline float Smooth(float x) {  // smoothstep on [0, 1]
  x = std::clamp(x, 0.0f, 1.0f);
  return x * x * (3 - 2 * x);
}

void Ellipse(cv::Mat& img, const View& v, const Eigen::Vector2d& c, double a_mm, double b_mm, double angle, int value) {
  cv::ellipse(img, v.Fix(c), cv::Size(v.FixLen(a_mm), v.FixLen(b_mm)), angle * 180 / kPi, 0, 360, cv::Scalar(value),
              cv::FILLED, kLine, kShift);
}

void Circle(cv::Mat& img, const View& v, const Eigen::Vector2d& c, double r_mm, int value) {
  cv::circle(img, v.Fix(c), v.FixLen(r_mm), cv::Scalar(value), cv::FILLED, kLine, kShift);
}

int Level(double x) { return std::clamp(static_cast<int>(std::lround(x)), 0, 255); }

// One cell, drawn by its content. The look (orientation of an egg, glint positions, pollen
// tone) is seeded by the cell id only, so a cell looks alike in every tile and scan.
void DrawCell(Canvas& cv_, const Cell& cell, const CellState& st, std::uint64_t seed, const BiologyOptions& bio,
              const RenderOptions& ro) {
  const View& v = cv_.v;
  Rng look(StreamSeed({seed, kTagCellLook, static_cast<std::uint64_t>(cell.id)}));
  const double jit = look.Normal(), ang = look.Uniform(0, 2 * kPi);
  const Eigen::Vector2d off(look.Normal(0, 0.12), look.Normal(0, 0.12));
  // Drawn only when asked, after the draws above, so that the default look stays byte for byte.
  auto capping_shift = [&] {
    return static_cast<float>(ro.capping_level_shift + (ro.capping_level_jitter > 0 ? look.Normal(0, ro.capping_level_jitter) : 0));
  };
  const double r = cell.radius_mm;
  const Eigen::Vector2d& c = cell.centre_mm;
  const double orient = cell.orientation_rad;
  // Light falls from the upper left: the far inner wall of an opening catches it.
  const float lx = 0.6f, ly = 0.8f;
  auto open_cell = [&](float rim, float deep, float bottom) {  // dark, a soft gradient up to the walls
    ShadeHex(cv_, c, r, orient, 0.42, 6, [=](float t, float ux, float uy) {
      const float wall = 1 - Smooth(t * 1.7f);  // 1 at the wall, 0 from ~0.6 r inwards
      const float lit = std::max(0.0f, ux * lx + uy * ly);
      return deep + (rim - deep) * wall * wall * wall + 12 * lit * wall * wall + bottom * Smooth((t - 0.6f) * 2.5f);
    });
  };
  switch (st.content) {
    case TrueCellContent::kEmpty:
      open_cell(104, 62, 8);
      break;
    case TrueCellContent::kEgg: {
      open_cell(104, 62, 8);
      // Upright when laid, tilting over the next days until it lies on the bottom.
      const double len = st.day_in_stage == 0 ? 0.22 : (st.day_in_stage == 1 ? 0.5 : 0.75);
      Ellipse(cv_.L, v, c + off, len, 0.2, ang, 226);
      break;
    }
    case TrueCellContent::kWorkerLarva:
    case TrueCellContent::kDroneLarva: {
      open_cell(104, 64, 6);
      const double days = st.content == TrueCellContent::kWorkerLarva ? bio.worker_larva_days : bio.drone_larva_days;
      const double g = std::min(1.0, (st.day_in_stage + 1) / std::max(1.0, days));
      const double rc = r * (0.16 + 0.34 * g), th = r * (0.16 + 0.5 * g);
      const cv::Size axes(v.FixLen(rc), v.FixLen(rc * 0.92));
      cv::ellipse(cv_.L, v.Fix(c + 0.5 * off), axes, ang * 180 / kPi, 0, 300, cv::Scalar(ro.larva_level), v.PxLen(th), kLine, kShift);
      cv::ellipse(cv_.L, v.Fix(c + 0.5 * off), axes, ang * 180 / kPi, 60, 180, cv::Scalar(Level(ro.larva_level + 14)),
                  std::max(1, v.PxLen(th * 0.3)), kLine, kShift);  // glossy highlight
      cv::ellipse(cv_.A, v.Fix(c + 0.5 * off), axes, ang * 180 / kPi, 0, 300, cv::Scalar(10), v.PxLen(th), kLine, kShift);
      break;
    }
    case TrueCellContent::kPollen: {
      const float base = static_cast<float>(118 + 16 * jit);
      ShadeHex(cv_, c, r, orient, 0.42, 45, [=](float t, float, float) {
        return base - 34 * (1 - Smooth(t * 4)) + 6 * Smooth(t * 1.5f);  // packed to the rim, a shadowed edge
      });
      break;
    }
    case TrueCellContent::kNectar: {
      ShadeHex(cv_, c, r, orient, 0.42, 4, [=](float t, float ux, float uy) {
        const float wall = 1 - Smooth(t * 3);
        const float lit = std::max(0.0f, ux * lx + uy * ly);
        return 42 + 44 * wall * wall + 10 * lit * wall;
      });
      // Liquid surface: a meniscus rim and a few specular glints towards the light.
      cv::ellipse(cv_.L, v.Fix(c), cv::Size(v.FixLen(0.8 * r), v.FixLen(0.8 * r)), -120 + 20 * jit, -50, 50,
                  cv::Scalar(104), std::max(1, v.PxLen(0.05 * r)), kLine, kShift);
      const int glints = ro.nectar_glints ? 1 + look.UniformInt(3) : 0;
      for (int k = 0; k < glints; ++k) {
        const double a = -2.1 + look.Normal(0, 0.6), d = look.Uniform(0.45, 0.85) * r;
        Circle(cv_.L, v, c + d * Eigen::Vector2d(std::cos(a), std::sin(a)), look.Uniform(0.04, 0.09) * r, 245);
      }
      break;
    }
    case TrueCellContent::kHoney: {  // flat smooth caps fill the cell up to a thin seam
      const float base = static_cast<float>(198 + 8 * jit) + capping_shift();
      ShadeHex(cv_, c, 1.1 * r, orient, 0.2, 8, [=](float t, float, float) { return base - 30 * (1 - Smooth(t * 12)); });
      break;
    }
    case TrueCellContent::kWorkerCapped: {  // porous, slightly domed
      const float base = static_cast<float>(8 * jit) + capping_shift();
      ShadeHex(cv_, c, 1.1 * r, orient, 0.25, 30, [=](float t, float, float) {
        return 128 + base + 50 * Smooth(t * 5) + 16 * Smooth(t * 1.2f);
      });
      break;
    }
    case TrueCellContent::kDroneCapped: {  // larger and more domed
      const float base = static_cast<float>(8 * jit) + capping_shift();
      ShadeHex(cv_, c, 1.1 * r, orient, 0.3, 30, [=](float t, float, float) {
        return 130 + base + 46 * Smooth(t * 5) + 40 * Smooth(t * 1.1f);
      });
      break;
    }
  }
}

// A worker bee seen from above: head, thorax, striped abdomen, folded translucent wings, legs
// and antennae. Local frame: x towards the head, y to the bee's side; k scales a 13 mm bee.
void DrawBee(Canvas& cv_, const Bee& bee, double level_shift = 0) {
  const View& v = cv_.v;
  const double k = bee.length_mm / 13.0;
  const Eigen::Matrix2d R = Eigen::Rotation2Dd(bee.heading).toRotationMatrix();
  auto P = [&](double x, double y) -> Eigen::Vector2d { return bee.centre_mm + R * Eigen::Vector2d(x * k, y * k); };
  const double h = bee.heading;
  const int tone = Level(8 * bee.tone) + static_cast<int>(std::lround(level_shift));

  // Legs and antennae first: the body hides their roots.
  const int leg_px = std::max(1, v.PxLen(0.15 * k));
  for (int sgn : {-1, 1}) {
    const std::array<std::array<double, 6>, 3> legs = {{{2.6, 0.8, 3.6, 2.6, 4.6, 3.2},
                                                        {1.9, 0.9, 1.6, 3.0, 0.6, 4.0},
                                                        {1.2, 0.8, -0.6, 2.8, -2.4, 4.0}}};
    for (const auto& l : legs) {
      std::vector<cv::Point> pts = {v.Fix(P(l[0], sgn * l[1])), v.Fix(P(l[2], sgn * l[3])), v.Fix(P(l[4], sgn * l[5]))};
      cv::polylines(cv_.L, pts, false, cv::Scalar(72), leg_px, kLine, kShift);
      if (!cv_.soft.empty()) cv::polylines(cv_.soft, pts, false, cv::Scalar(255), leg_px, cv::LINE_8, kShift);
    }
    std::vector<cv::Point> ant = {v.Fix(P(5.1, sgn * 0.4)), v.Fix(P(6.2, sgn * 1.1)), v.Fix(P(7.0, sgn * 2.0))};
    cv::polylines(cv_.L, ant, false, cv::Scalar(60), std::max(1, v.PxLen(0.12 * k)), kLine, kShift);
    if (!cv_.soft.empty()) cv::polylines(cv_.soft, ant, false, cv::Scalar(255), std::max(1, v.PxLen(0.12 * k)), cv::LINE_8, kShift);
  }
  // Body parts: into L, the texture amplitude (hairs) and the body mask; no wing over them.
  struct Part { double x, a, b; int level, amp; };
  const int head = static_cast<int>(std::lround(82 + level_shift));
  const std::array<Part, 3> parts = {{{-2.6, 3.9, 2.25, 160 + tone, 18}, {1.9, 1.9, 1.85, 124 + tone, 36}, {4.3, 1.05, 1.6, head, 14}}};
  for (const auto& p : parts) {
    Ellipse(cv_.L, v, P(p.x, 0), p.a * k, p.b * k, h, Level(p.level));
    Ellipse(cv_.A, v, P(p.x, 0), p.a * k, p.b * k, h, p.amp);
    Ellipse(cv_.M, v, P(p.x, 0), p.a * k, p.b * k, h, 255);
    Ellipse(cv_.wing, v, P(p.x, 0), p.a * k, p.b * k, h, 0);
    if (!cv_.soft.empty()) Ellipse(cv_.soft, v, P(p.x, 0), p.a * k, p.b * k, h, 255);
  }
  // Abdomen bands: dark tergite edges, polygons clipped to the abdomen ellipse.
  const double ax = -2.6, aa = 3.9, ab = 2.25;
  for (double t0 : {-0.66, -0.36, -0.06, 0.24}) {
    const double t1 = t0 + 0.13;
    std::vector<cv::Point> pts;
    for (int i = 0; i <= 4; ++i) {
      const double t = t0 + (t1 - t0) * i / 4;
      pts.push_back(v.Fix(P(ax + t * aa, -ab * std::sqrt(std::max(0.0, 1 - t * t)))));
    }
    for (int i = 4; i >= 0; --i) {
      const double t = t0 + (t1 - t0) * i / 4;
      pts.push_back(v.Fix(P(ax + t * aa, ab * std::sqrt(std::max(0.0, 1 - t * t)))));
    }
    FillPoly(cv_.L, pts, Level(122 + tone));  // soft bands: blurred with the body later
  }
  Ellipse(cv_.L, v, P(-6.2, 0), 0.35 * k, 0.3 * k, h, Level(84 + level_shift));  // tip
  for (int sgn : {-1, 1}) Ellipse(cv_.L, v, P(4.25, sgn * 1.15), 0.75 * k, 0.42 * k, h, 54);  // eyes
  // Wings, folded over the abdomen (a little spread on some bees).
  for (int sgn : {-1, 1}) {
    const double wa = h + kPi + sgn * (0.12 + bee.wing_spread);
    const Eigen::Vector2d root = P(1.2, sgn * 0.9);
    const Eigen::Vector2d centre = root + 3.6 * k * Eigen::Vector2d(std::cos(wa), std::sin(wa));
    Ellipse(cv_.wing, v, centre, 3.8 * k, 1.25 * k, wa, 110);
  }
}

// The wooden frame strips and the dark housing beyond the frames, where they meet the tile's view.
void DrawFramesAndHousing(Canvas& c, const Comb& comb, const Rect_mm& view) {
  auto fill_rect = [&](const Rect_mm& r, int level, int amp) {
    const cv::Point a = c.v.Fix({r.x0, r.y0}), b = c.v.Fix({r.x1, r.y1});
    std::vector<cv::Point> pts = {a, {b.x, a.y}, b, {a.x, b.y}};
    const cv::Point* p = pts.data();
    const int n = 4;
    cv::fillPoly(c.L, &p, &n, 1, cv::Scalar(level), cv::LINE_8, kShift);
    cv::fillPoly(c.A, &p, &n, 1, cv::Scalar(amp), cv::LINE_8, kShift);
  };
  const double big = 1e4;
  const Rect_mm& e = comb.extent;
  for (const Rect_mm& r : {Rect_mm{-big, -big, big, e.y0}, Rect_mm{-big, e.y1, big, big}, Rect_mm{-big, e.y0, e.x0, e.y1},
                           Rect_mm{e.x1, e.y0, big, e.y1}})
    if (r.x0 < view.x1 && r.x1 > view.x0 && r.y0 < view.y1 && r.y1 > view.y0) fill_rect(r, kHousingLevel, 20);
  for (std::size_t k = 0; k < comb.frames.size(); ++k) {
    const Rect_mm& f = comb.frames[k];
    const Rect_mm& in = comb.interiors[k];
    for (const Rect_mm& r : {Rect_mm{f.x0, f.y0, f.x1, in.y0}, Rect_mm{f.x0, in.y1, f.x1, f.y1}, Rect_mm{f.x0, in.y0, in.x0, in.y1},
                             Rect_mm{in.x1, in.y0, f.x1, in.y1}})
      if (r.x1 > r.x0 && r.y1 > r.y0 && r.x0 < view.x1 && r.x1 > view.x0 && r.y0 < view.y1 && r.y1 > view.y0)
        fill_rect(r, kWoodLevel, 45);
  }
}

// Periodic band-limited noise (spectral synthesis), mean 128, sd ~40.
cv::Mat SpectralNoise(int n, std::uint64_t seed, double min_wavelength, double max_wavelength, double beta) {
  Rng rng(seed);
  cv::Mat white(n, n, CV_32F);
  for (int y = 0; y < n; ++y)
    for (int x = 0; x < n; ++x) white.at<float>(y, x) = static_cast<float>(rng.Normal());
  cv::Mat spec;
  cv::dft(white, spec, cv::DFT_COMPLEX_OUTPUT);
  const double f_hi = n / min_wavelength, f_lo = n / max_wavelength;
  for (int y = 0; y < n; ++y) {
    const double fy = std::min(y, n - y);
    for (int x = 0; x < n; ++x) {
      const double fx = std::min(x, n - x), f = std::hypot(fx, fy);
      const double w = f < 0.5 ? 0 : std::pow(f, -beta / 2) * std::exp(-(f / f_hi) * (f / f_hi)) * (1 - std::exp(-(f / f_lo) * (f / f_lo)));
      spec.at<cv::Vec2f>(y, x) *= static_cast<float>(w);
    }
  }
  cv::Mat real;
  cv::dft(spec, real, cv::DFT_INVERSE | cv::DFT_REAL_OUTPUT | cv::DFT_SCALE);
  cv::Scalar mean, sd;
  cv::meanStdDev(real, mean, sd);
  cv::Mat out;
  real.convertTo(out, CV_8U, 40.0 / std::max(1e-9, sd[0]), 128 - 40.0 * mean[0] / std::max(1e-9, sd[0]));
  return out;
}

}  // namespace

Renderer::Renderer(const SimulatorOptions& o, std::shared_ptr<const Surface> surface) : o_(o), surface_(std::move(surface)) {
  const auto seed = static_cast<std::uint64_t>(o.seed);
  if (surface_) {
    // Tiles coarser than the photo: average it down once (INTER_AREA) so that sampling does not alias.
    const double factor = surface_->mm_per_px / o.render.scale_mm_per_px;
    const cv::Mat& photo = surface_->image;
    if (factor < 0.8) cv::resize(photo, surface_px_, cv::Size(), factor, factor, cv::INTER_AREA);
    else surface_px_ = photo;
    // A resize maps pixel centres: source u = (i + 0.5) k - 0.5 with k = source / destination size.
    const Eigen::Vector2d k(double(photo.cols) / surface_px_.cols, double(photo.rows) / surface_px_.rows);
    surface_texel_mm_ = surface_->mm_per_px * k;
    surface_origin_px_ = Eigen::Vector2d(0.5 - 0.5 / k.x(), 0.5 - 0.5 / k.y());
  }
  auto mips = [](cv::Mat base, int levels) {
    std::vector<cv::Mat> out{base};
    for (int i = 1; i < levels; ++i) {
      cv::Mat half;
      cv::resize(out.back(), half, cv::Size(), 0.5, 0.5, cv::INTER_AREA);  // exact 2x2 means: stays periodic
      out.push_back(half);
    }
    return out;
  };
  // Wax: soft mottling from 0.3 mm to 15 mm at 0.05 mm per texel (51.2 mm period).
  wax_.texel_mm = 0.05;
  wax_.levels = mips(SpectralNoise(1024, StreamSeed({seed, kTagTexture, 1}), 6, 300, 1.8), 4);
  // Fine: porous caps, pollen grains, bee hair; 0.14 to 1.6 mm at 0.02 mm per texel.
  fine_.texel_mm = 0.02;
  fine_.levels = mips(SpectralNoise(512, StreamSeed({seed, kTagTexture, 2}), 7, 80, 1.2), 5);

  if (o.render.lens_distortion) {
    const int W = o.render.image_width_px, H = o.render.image_height_px;
    const cv::Mat K(3, 3, CV_64F, const_cast<double*>(o.render.camera_matrix.data()));
    const cv::Mat D(1, 5, CV_64F, const_cast<double*>(o.render.distortion_coeffs.data()));
    std::vector<cv::Point2f> distorted;
    distorted.reserve(static_cast<std::size_t>(W) * H);
    for (int y = 0; y < H; ++y)
      for (int x = 0; x < W; ++x) distorted.emplace_back(static_cast<float>(x), static_cast<float>(y));
    std::vector<cv::Point2f> ideal;
    cv::undistortPoints(distorted, ideal, K, D, cv::noArray(), K);
    map_x_.create(H, W, CV_32F);
    map_y_.create(H, W, CV_32F);
    for (int y = 0; y < H; ++y)
      for (int x = 0; x < W; ++x) {
        map_x_.at<float>(y, x) = ideal[static_cast<std::size_t>(y) * W + x].x;
        map_y_.at<float>(y, x) = ideal[static_cast<std::size_t>(y) * W + x].y;
      }
  }

  // Body area of a 13 mm bee, measured by drawing one; the bee count per scan follows from it.
  Canvas c{View{{0, 0}, 0.05, 400, 400}, {}, {}, {}, {}, {}};
  c.L = cv::Mat::zeros(400, 400, CV_8U);
  c.A = c.L.clone(); c.M = c.L.clone(); c.wing = c.L.clone();
  DrawBee(c, Bee{{0, 0}, 0, 13, 0, 0});
  const double a13 = cv::countNonZero(c.M) * 0.05 * 0.05;
  const double lo = o.render.bee_length_min_mm, hi = o.render.bee_length_max_mm;
  const double mean_l2 = hi > lo ? (hi * hi * hi - lo * lo * lo) / (3 * (hi - lo)) : lo * lo;
  mean_bee_area_mm2_ = a13 * mean_l2 / 169.0;
}

void Renderer::Sample(const Texture& t, const Eigen::Vector2d& top_left_mm, double scale, cv::Mat* out) const {
  int level = 0;
  while (level + 1 < static_cast<int>(t.levels.size()) && t.texel_mm * (1 << (level + 1)) <= scale * 1.3) ++level;
  const cv::Mat& tex = t.levels[level];
  const double texel = t.texel_mm * (1 << level);
  const double n = tex.cols;
  auto wrap = [n](double x) { const double m = std::fmod(x, n); return m < 0 ? m + n : m; };
  const cv::Matx23d M(scale / texel, 0, wrap(top_left_mm.x() / texel), 0, scale / texel, wrap(top_left_mm.y() / texel));
  cv::warpAffine(tex, *out, M, cv::Size(o_.render.image_width_px, o_.render.image_height_px),
                 cv::INTER_LINEAR | cv::WARP_INVERSE_MAP, cv::BORDER_WRAP);
}

void Renderer::SampleSurface(const Eigen::Vector2d& top_left_mm, cv::Mat* out) const {
  // Tile pixel x lies at top_left + x * scale mm, i.e. at photo pixel (top_left + x * scale) / texel - origin.
  const double s = o_.render.scale_mm_per_px;
  const Eigen::Vector2d& t = surface_texel_mm_;
  const cv::Matx23d M(s / t.x(), 0, top_left_mm.x() / t.x() - surface_origin_px_.x(), 0, s / t.y(),
                      top_left_mm.y() / t.y() - surface_origin_px_.y());
  // Beyond the photo: the dark housing, as beyond a simulated comb.
  cv::warpAffine(surface_px_, *out, M, cv::Size(o_.render.image_width_px, o_.render.image_height_px),
                 cv::INTER_LINEAR | cv::WARP_INVERSE_MAP, cv::BORDER_CONSTANT, cv::Scalar(kHousingLevel));
}

Eigen::Vector2d Renderer::Distort(const Eigen::Vector2d& p) const {
  const auto& K = o_.render.camera_matrix;
  const auto& D = o_.render.distortion_coeffs;
  const double x = (p.x() - K[2]) / K[0], y = (p.y() - K[5]) / K[4];
  const double r2 = x * x + y * y;
  const double radial = 1 + D[0] * r2 + D[1] * r2 * r2 + D[4] * r2 * r2 * r2;
  const double xd = x * radial + 2 * D[2] * x * y + D[3] * (r2 + 2 * x * x);
  const double yd = y * radial + D[2] * (r2 + 2 * y * y) + 2 * D[3] * x * y;
  return {xd * K[0] + K[2], yd * K[4] + K[5]};
}

namespace {
Rect_mm BeeRegion(const Comb& comb) {
  return {comb.extent.x0 - 10, comb.extent.y0 - 10, comb.extent.x1 + 10, comb.extent.y1 + 10};
}
}  // namespace

Bee Renderer::PlaceBee(const Comb& comb, Rng& rng) const {
  const auto& ro = o_.render;
  const Rect_mm region = BeeRegion(comb);
  Bee b;
  if (rng.Bernoulli(ro.bee_nest_preference)) {  // nurse bees crowd the brood nest
    const NestEllipse& e = comb.nests[rng.UniformInt(static_cast<int>(comb.nests.size()))];
    const double rr = std::sqrt(rng.Uniform()), a = rng.Uniform(0, 2 * kPi);
    b.centre_mm = e.centre_mm + Eigen::Vector2d(rr * e.semi_x_mm * std::cos(a), rr * e.semi_y_mm * std::sin(a));
  } else {
    b.centre_mm = {rng.Uniform(region.x0, region.x1), rng.Uniform(region.y0, region.y1)};
  }
  b.heading = rng.Uniform(0, 2 * kPi);
  b.length_mm = rng.Uniform(ro.bee_length_min_mm, ro.bee_length_max_mm);
  b.wing_spread = rng.Bernoulli(0.25) ? rng.Uniform(0, 0.5) : 0;
  b.tone = std::clamp(rng.Normal(), -2.0, 2.0);
  return b;
}

std::vector<Bee> Renderer::BeesOfScan(const Comb& comb, std::int64_t scan_id) const {
  const auto& ro = o_.render;
  std::vector<Bee> bees;
  if (ro.bee_coverage <= 0) return bees;
  const Rect_mm region = BeeRegion(comb);
  const double area = (region.x1 - region.x0) * (region.y1 - region.y0);
  // Bodies dropped independently cover 1 - exp(-n a / A) of the area: invert for n.
  const int n = static_cast<int>(std::lround(-std::log(1 - ro.bee_coverage) * area / mean_bee_area_mm2_));
  Rng rng(StreamSeed({static_cast<std::uint64_t>(o_.seed), kTagBees, static_cast<std::uint64_t>(scan_id)}));
  bees.reserve(n);
  for (int i = 0; i < n; ++i) bees.push_back(PlaceBee(comb, rng));
  return bees;
}

std::vector<Bee> Renderer::BeesAtFrame(const Comb& comb, std::int64_t scan_id, int tile_index, int frame) const {
  std::vector<Bee> bees = BeesOfScan(comb, scan_id);
  if (frame <= 0) return bees;
  const BurstOptions& bo = o_.burst;
  const double turn_sd = bo.bee_turn_sd_deg * kPi / 180;
  for (std::size_t i = 0; i < bees.size(); ++i) {
    Rng rng(StreamSeed({static_cast<std::uint64_t>(o_.seed), kTagBurst, static_cast<std::uint64_t>(scan_id),
                        static_cast<std::uint64_t>(tile_index), i}));
    bool still = rng.Bernoulli(bo.bee_still_share);
    double step_mm = rng.Uniform(0.5, 1.5) * bo.bee_walk_speed_mm_per_s * bo.seconds_per_frame;
    Bee& b = bees[i];
    for (int f = 1; f <= frame; ++f) {
      // Both draws every frame, so a bee's walk does not depend on what it did before.
      const bool leaves = rng.Bernoulli(bo.bee_leave_probability);
      const double turn = rng.Normal(0, turn_sd);
      if (leaves) {  // another bee lands somewhere: the number on the comb stays the same
        b = PlaceBee(comb, rng);
        still = rng.Bernoulli(bo.bee_still_share);
        step_mm = rng.Uniform(0.5, 1.5) * bo.bee_walk_speed_mm_per_s * bo.seconds_per_frame;
      } else if (!still) {
        b.heading += turn;
        b.centre_mm += step_mm * Eigen::Vector2d(std::cos(b.heading), std::sin(b.heading));
      }
    }
  }
  return bees;
}

std::vector<int> Renderer::CellsOfTile(const Comb& comb, const Eigen::Vector2d& true_pos) const {
  const auto& ro = o_.render;
  const double s = ro.scale_mm_per_px;
  const Eigen::Vector2d top_left = true_pos - Eigen::Vector2d(ro.image_width_px * 0.5, ro.image_height_px * 0.5) * s;
  const Rect_mm view{top_left.x(), top_left.y(), top_left.x() + ro.image_width_px * s, top_left.y() + ro.image_height_px * s};
  const double margin = o_.comb.drone_cell_radius_mm * 1.2 + 1;
  return comb.CellsIn(view, margin);
}

void Renderer::FillTruth(const Comb& comb, const Biology& biology, int day, const Eigen::Vector2d& true_pos,
                         const std::vector<int>& cells, const std::function<bool(const Eigen::Vector2d&)>& masked,
                         TileGroundTruth* truth) const {
  const auto& ro = o_.render;
  const int W = ro.image_width_px, H = ro.image_height_px;
  const double s = ro.scale_mm_per_px;
  const View v{true_pos, s, W, H};
  truth->true_camera_position_mm = true_pos;
  truth->cells.clear();
  for (int i : cells) {
    const Cell& cell = comb.cells[i];
    CellTruth t;
    t.cell_id = cell.id;
    t.centre_mm = cell.centre_mm;
    t.radius_mm = cell.radius_mm;
    const Eigen::Vector2d ideal = v.Px(cell.centre_mm);
    t.centre_px = ro.lens_distortion ? Distort(ideal) : ideal;
    if (t.centre_px.x() < 0 || t.centre_px.y() < 0 || t.centre_px.x() >= W || t.centre_px.y() >= H) continue;
    t.radius_px = cell.radius_mm / s;
    const CellState& st = biology.At(day, i);
    t.content = st.content;
    t.day_in_stage = st.day_in_stage;
    t.drone_cell = cell.drone;
    const double rp = t.radius_px;
    bool partial = ideal.x() - rp < 0 || ideal.y() - rp < 0 || ideal.x() + rp > W || ideal.y() + rp > H;
    for (int k = 0; k < 16 && !partial; ++k) {
      const double a = 2 * kPi * k / 16;
      partial = masked(ideal + 0.9 * rp * Eigen::Vector2d(std::cos(a), std::sin(a))) ||
                (k % 2 == 0 && masked(ideal + 0.5 * rp * Eigen::Vector2d(std::cos(a), std::sin(a))));
    }
    if (masked(ideal)) t.visibility = CellVisibility::kHiddenByBee;
    else if (partial) t.visibility = CellVisibility::kPartiallyOccluded;
    else t.visibility = CellVisibility::kFullyVisible;
    truth->cells.push_back(t);
  }
}

namespace {
// Whether a mask is set at a pixel, rounded to the nearest; false outside the image.
bool MaskAt(const cv::Mat& mask, const Eigen::Vector2d& q) {
  const int x = static_cast<int>(std::lround(q.x())), y = static_cast<int>(std::lround(q.y()));
  return x >= 0 && y >= 0 && x < mask.cols && y < mask.rows && mask.at<std::uint8_t>(y, x) != 0;
}
}  // namespace

void Renderer::TruthUnderMask(const Comb& comb, const Biology& biology, int day, const Eigen::Vector2d& true_pos,
                              const cv::Mat& bee_mask, TileGroundTruth* truth) const {
  const bool distorted = o_.render.lens_distortion;
  FillTruth(comb, biology, day, true_pos, CellsOfTile(comb, true_pos),
            [&](const Eigen::Vector2d& ideal) { return MaskAt(bee_mask, distorted ? Distort(ideal) : ideal); }, truth);
}

void Renderer::Render(const Comb& comb, const Biology& biology, int day, std::int64_t scan_id, int tile_index, int frame,
                      const Eigen::Vector2d& true_pos, cv::Mat* image, TileGroundTruth* truth, cv::Mat* bee_mask) const {
  const auto& ro = o_.render;
  const int W = ro.image_width_px, H = ro.image_height_px;
  const double s = ro.scale_mm_per_px;
  const std::uint64_t seed = static_cast<std::uint64_t>(o_.seed);
  Rng rng(StreamSeed({seed, kTagTile, static_cast<std::uint64_t>(scan_id), static_cast<std::uint64_t>(tile_index)}));

  Canvas c{View{true_pos, s, W, H}, {}, {}, {}, {}, {}};
  const Eigen::Vector2d top_left = true_pos - Eigen::Vector2d(W * 0.5, H * 0.5) * s;
  const Rect_mm view{top_left.x(), top_left.y(), top_left.x() + W * s, top_left.y() + H * s};

  c.M = cv::Mat::zeros(H, W, CV_8U);
  c.wing = cv::Mat::zeros(H, W, CV_8U);
  const std::vector<int> cells = CellsOfTile(comb, true_pos);
  if (surface_) {
    // A real comb face: the photo is wax and cells at once, with its own texture (none added).
    SampleSurface(top_left, &c.L);
    c.A = cv::Mat::zeros(H, W, CV_8U);
  } else {
    // Wax everywhere, then wood and the housing where there is no wax; then the cells.
    Sample(wax_, top_left, s, &c.L);
    c.L.convertTo(c.L, CV_8U, 0.35, kWaxLevel - 0.35 * 128);
    c.A = cv::Mat(H, W, CV_8U, cv::Scalar(14));
    DrawFramesAndHousing(c, comb, view);
    for (int i : cells) DrawCell(c, comb.cells[i], biology.At(day, i), seed, o_.biology, ro);
  }

  // Bees touching the tile.
  c.soft = cv::Mat::zeros(H, W, CV_8U);
  int bees_drawn = 0;
  for (const Bee& b : BeesAtFrame(comb, scan_id, tile_index, frame)) {
    const double reach = 0.6 * b.length_mm + 2;
    if (b.centre_mm.x() + reach < view.x0 || b.centre_mm.x() - reach > view.x1 || b.centre_mm.y() + reach < view.y0 ||
        b.centre_mm.y() - reach > view.y1)
      continue;
    DrawBee(c, b, ro.bee_level_shift);
    ++bees_drawn;
  }
  // Bees are hairy, move and stand above the focal plane: soften them (and only them) a little.
  cv::Mat L_soft, soft_w;
  if (bees_drawn > 0) {
    // Two box passes of odd width w approximate a Gaussian of sd sqrt((w^2 - 1) / 6) cheaply.
    auto soften = [](const cv::Mat& src, cv::Mat& dst, double sigma) {
      const int w = 2 * static_cast<int>(std::sqrt(6 * sigma * sigma + 1) / 2) + 1;
      cv::blur(src, dst, cv::Size(w, w), cv::Point(-1, -1), cv::BORDER_REPLICATE);
      cv::blur(dst, dst, cv::Size(w, w), cv::Point(-1, -1), cv::BORDER_REPLICATE);
    };
    const double sb = std::max(0.9, ro.bee_soften_mm / s);
    soften(c.L, L_soft, sb);
    soften(c.soft, soft_w, 1.5 * sb);
    soften(c.wing, c.wing, sb);
  }

  // Ground truth from the undistorted geometry.
  if (truth) {
    FillTruth(comb, biology, day, true_pos, cells, [&](const Eigen::Vector2d& ideal) { return MaskAt(c.M, ideal); }, truth);
  }

  // Compose: brightness + texture * amplitude, then translucent wings.
  cv::Mat tex;
  Sample(fine_, top_left, s, &tex);
  cv::Mat img(H, W, CV_8U);
  for (int y = 0; y < H; ++y) {
    const std::uint8_t* l = c.L.ptr<std::uint8_t>(y);
    const std::uint8_t* a = c.A.ptr<std::uint8_t>(y);
    const std::uint8_t* t = tex.ptr<std::uint8_t>(y);
    const std::uint8_t* w = c.wing.ptr<std::uint8_t>(y);
    std::uint8_t* out = img.ptr<std::uint8_t>(y);
    const std::uint8_t* ls = L_soft.empty() ? nullptr : L_soft.ptr<std::uint8_t>(y);
    const std::uint8_t* sw = soft_w.empty() ? nullptr : soft_w.ptr<std::uint8_t>(y);
    for (int x = 0; x < W; ++x) {
      int base = l[x];
      if (ls) base += ((ls[x] - base) * std::min(256, 2 * sw[x])) >> 8;
      int v = base + (((t[x] - 128) * a[x]) >> 6);
      v += ((ro.wing_level + ((t[x] - 128) >> 2) - v) * w[x]) >> 8;
      out[x] = static_cast<std::uint8_t>(std::clamp(v, 0, 255));
    }
  }

  if (ro.lens_distortion) {
    cv::remap(img, img, map_x_, map_y_, cv::INTER_LINEAR, cv::BORDER_REPLICATE);
    if (bee_mask) cv::remap(c.M, c.M, map_x_, map_y_, cv::INTER_NEAREST, cv::BORDER_CONSTANT);
  }

  // Defocus.
  const double sigma_px = rng.Uniform(ro.defocus_sigma_min_mm, ro.defocus_sigma_max_mm) / s;
  if (sigma_px > 0.15) cv::GaussianBlur(img, img, cv::Size(0, 0), sigma_px, sigma_px, cv::BORDER_REPLICATE);

  // Exposure, illumination gradient, vignetting and sensor noise in one pass.
  const double exposure = std::clamp(1 + rng.Normal(0, ro.exposure_jitter), 0.5, 1.5);
  const double g_ang = rng.Uniform(0, 2 * kPi), g_mag = 0.5 * rng.Uniform(0, ro.illumination_gradient);
  const double gx = g_mag * std::cos(g_ang), gy = g_mag * std::sin(g_ang);
  std::vector<float> col_lin(W), col_vig(W);
  for (int x = 0; x < W; ++x) {
    const double u = 2.0 * x / (W - 1) - 1;
    col_lin[x] = static_cast<float>(gx * u);
    col_vig[x] = static_cast<float>(0.5 * ro.vignetting * u * u);
  }
  // Domain randomisation beyond the defaults (issue 15; off unless set, and drawn only then, so
  // that a default tile keeps its bytes): the tile's noise sd here, its contrast and JPEG quality
  // after the noise.
  double noise_sigma = ro.noise_sigma;
  if (ro.noise_sigma_spread > 0)
    noise_sigma = std::max(0.0, rng.Uniform(ro.noise_sigma - ro.noise_sigma_spread, ro.noise_sigma + ro.noise_sigma_spread));
  std::uint64_t state = rng.Next() | 1;  // xorshift64*: fast noise, seeded from the tile's stream
  const float noise_scale = static_cast<float>(noise_sigma / 147.8);  // sd of a sum of 4 bytes
  for (int y = 0; y < H; ++y) {
    const double v = 2.0 * y / (H - 1) - 1;
    const float row_lin = static_cast<float>(1 + gy * v), row_vig = static_cast<float>(1 - 0.5 * ro.vignetting * v * v);
    std::uint8_t* p = img.ptr<std::uint8_t>(y);
    for (int x = 0; x < W; x += 2) {
      state ^= state >> 12; state ^= state << 25; state ^= state >> 27;
      const std::uint64_t r = state * 0x2545F4914F6CDD1Dull;
      const int n0 = static_cast<int>(r & 0xFF) + static_cast<int>((r >> 8) & 0xFF) + static_cast<int>((r >> 16) & 0xFF) +
                     static_cast<int>((r >> 24) & 0xFF) - 510;
      const int n1 = static_cast<int>((r >> 32) & 0xFF) + static_cast<int>((r >> 40) & 0xFF) +
                     static_cast<int>((r >> 48) & 0xFF) + static_cast<int>((r >> 56) & 0xFF) - 510;
      for (int j = 0; j < 2 && x + j < W; ++j) {
        const float gain = static_cast<float>(exposure) * (row_lin + col_lin[x + j]) * (row_vig - col_vig[x + j]);
        const float val = p[x + j] * gain + (j == 0 ? n0 : n1) * noise_scale;
        p[x + j] = static_cast<std::uint8_t>(std::clamp(static_cast<int>(val + 0.5f), 0, 255));
      }
    }
  }

  if (ro.contrast_jitter > 0) {  // about the tile's mean, as a camera's gamma or gain curve would
    const double c = std::clamp(1 + rng.Normal(0, ro.contrast_jitter), 0.5, 1.5);
    img.convertTo(img, CV_8U, c, (1 - c) * cv::mean(img)[0]);
  }
  int quality = ro.jpeg_quality;
  if (ro.jpeg_quality > 0 && ro.jpeg_quality_min > 0) quality = ro.jpeg_quality_min + rng.UniformInt(ro.jpeg_quality - ro.jpeg_quality_min + 1);
  if (quality > 0) {
    std::vector<std::uint8_t> buf;
    cv::imencode(".jpg", img, buf, {cv::IMWRITE_JPEG_QUALITY, quality});
    img = cv::imdecode(buf, cv::IMREAD_GRAYSCALE);
  }
  *image = img;
  if (bee_mask) *bee_mask = c.M;
}

}  // namespace combmap::sim::detail
