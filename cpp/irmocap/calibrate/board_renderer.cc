#include "irmocap/calibrate/board_renderer.h"

#include <algorithm>
#include <cmath>
#include <random>
#include <vector>

#include "irmocap/util/check.h"

namespace irmocap {

void BoardRenderOptions::Check() const {
  IRMOCAP_THROW_CHECK(samples_per_axis >= 1 && samples_per_axis <= 16)
      << "samples_per_axis must be in [1, 16], got " << samples_per_axis;
  IRMOCAP_THROW_CHECK(std::isfinite(margin_mm) && margin_mm >= 0.0) << "margin_mm must be >= 0, got " << margin_mm;
  for (const double level : {black_level, white_level, background_level}) {
    IRMOCAP_THROW_CHECK(std::isfinite(level) && level >= 0.0 && level <= 255.0)
        << "grey levels (black_level, white_level, background_level) must be in [0, 255], got " << level;
  }
  IRMOCAP_THROW_CHECK(std::isfinite(blur_sigma_px) && blur_sigma_px >= 0.0 && blur_sigma_px <= 20.0)
      << "blur_sigma_px must be in [0, 20], got " << blur_sigma_px;
  IRMOCAP_THROW_CHECK(std::isfinite(noise_sigma) && noise_sigma >= 0.0)
      << "noise_sigma must be >= 0, got " << noise_sigma;
}

namespace {

// Separable Gaussian blur with edge clamping, in place.
void GaussianBlur(int width, int height, double sigma, std::vector<double>* image) {
  const int radius = std::max(1, static_cast<int>(std::ceil(3.0 * sigma)));
  std::vector<double> kernel(static_cast<size_t>(2 * radius + 1));
  double sum = 0.0;
  for (int k = -radius; k <= radius; ++k) sum += kernel[static_cast<size_t>(k + radius)] = std::exp(-0.5 * k * k / (sigma * sigma));
  for (double& w : kernel) w /= sum;
  std::vector<double> tmp(image->size());
  const auto at = [width](int x, int y) { return static_cast<size_t>(y) * static_cast<size_t>(width) + static_cast<size_t>(x); };
  for (int y = 0; y < height; ++y)
    for (int x = 0; x < width; ++x) {
      double acc = 0.0;
      for (int k = -radius; k <= radius; ++k) acc += kernel[static_cast<size_t>(k + radius)] * (*image)[at(std::clamp(x + k, 0, width - 1), y)];
      tmp[at(x, y)] = acc;
    }
  for (int y = 0; y < height; ++y)
    for (int x = 0; x < width; ++x) {
      double acc = 0.0;
      for (int k = -radius; k <= radius; ++k) acc += kernel[static_cast<size_t>(k + radius)] * tmp[at(x, std::clamp(y + k, 0, height - 1))];
      (*image)[at(x, y)] = acc;
    }
}

// Standard normal deviates from a 64-bit Mersenne Twister by Box-Muller: the same numbers with every
// standard library (std::normal_distribution is implementation-defined).
class NormalNoise {
 public:
  explicit NormalNoise(uint64_t seed) : engine_(seed) {}
  double Next() {
    if (has_spare_) {
      has_spare_ = false;
      return spare_;
    }
    constexpr double kScale = 1.0 / 9007199254740992.0;  // 2^-53
    const double u1 = (static_cast<double>(engine_() >> 11) + 1.0) * kScale;  // (0, 1]
    const double u2 = static_cast<double>(engine_() >> 11) * kScale;
    const double r = std::sqrt(-2.0 * std::log(u1));
    spare_ = r * std::sin(2.0 * M_PI * u2);
    has_spare_ = true;
    return r * std::cos(2.0 * M_PI * u2);
  }

 private:
  std::mt19937_64 engine_;
  double spare_ = 0.0;
  bool has_spare_ = false;
};

}  // namespace

FrameBuffer RenderBoardImage(const CameraModel& camera, const Rigid3& cam_from_board, const CalibrationBoard& board,
                             const BoardRenderOptions& options) {
  camera.Check();
  board.Check();
  options.Check();
  IRMOCAP_THROW_CHECK(IsRotation(cam_from_board.rotation, 1e-6))
      << "cam_from_board.rotation must be a proper rotation (orthonormal, det +1)";
  const int width = camera.width, height = camera.height, n = options.samples_per_axis;
  const Rigid3 board_from_cam = cam_from_board.Inverse();
  // Board plane in the camera frame: normal . X = offset.
  const Vec3d normal = cam_from_board.rotation * Vec3d(0.0, 0.0, 1.0);
  const double offset = glm::dot(normal, cam_from_board.translation);
  const double min_x = board.MinXMm() - options.margin_mm, max_x = board.MaxXMm() + options.margin_mm;
  const double min_y = board.MinYMm() - options.margin_mm, max_y = board.MaxYMm() + options.margin_mm;

  // Undistortion is the costly part: do it exactly on the lattice of pixel corners and interpolate
  // bilinearly inside each pixel. The map is smooth: the interpolation error is below 1e-3 px even
  // in the corners of a strongly distorted VGA image (h^2/8 times the map's curvature).
  const size_t lattice_width = static_cast<size_t>(width) + 1;
  std::vector<Vec2d> lattice(lattice_width * (static_cast<size_t>(height) + 1));
  for (int y = 0; y <= height; ++y)
    for (int x = 0; x <= width; ++x) {
      lattice[static_cast<size_t>(y) * lattice_width + static_cast<size_t>(x)] =
          camera.NormalizedFromPixel({x - 0.5, y - 0.5});
    }
  const auto level_at = [&](const Vec2d& xy) {
    const Vec3d ray(xy.x, xy.y, 1.0);
    const double denominator = glm::dot(normal, ray);
    if (std::abs(denominator) < 1e-12) return options.background_level;
    const double depth = offset / denominator;  // ray parameter = z in the camera frame
    if (!(depth > 0.0)) return options.background_level;
    const Vec3d in_board = board_from_cam * (depth * ray);
    if (in_board.x < min_x || in_board.x >= max_x || in_board.y < min_y || in_board.y >= max_y) {
      return options.background_level;
    }
    return board.IsBlackAt(in_board.x, in_board.y) ? options.black_level : options.white_level;
  };

  // Grey level at every pixel corner. A pixel whose four corners agree lies inside one square
  // (squares are many pixels wide and edges are straight at this scale), so it needs no sampling.
  std::vector<double> corner_level(lattice.size());
  for (size_t i = 0; i < lattice.size(); ++i) corner_level[i] = level_at(lattice[i]);

  std::vector<double> image(static_cast<size_t>(width) * static_cast<size_t>(height));
  for (int y = 0; y < height; ++y)
    for (int x = 0; x < width; ++x) {
      // Pixel (x, y) covers [x - 0.5, x + 0.5) x [y - 0.5, y + 0.5): its lattice corners.
      const size_t at = static_cast<size_t>(y) * lattice_width + static_cast<size_t>(x);
      const size_t corners[4] = {at, at + 1, at + lattice_width, at + lattice_width + 1};
      double& pixel = image[static_cast<size_t>(y) * static_cast<size_t>(width) + static_cast<size_t>(x)];
      const double level = corner_level[corners[0]];
      if (corner_level[corners[1]] == level && corner_level[corners[2]] == level && corner_level[corners[3]] == level) {
        pixel = level;
        continue;
      }
      const Vec2d n00 = lattice[corners[0]], n10 = lattice[corners[1]], n01 = lattice[corners[2]],
                  n11 = lattice[corners[3]];
      double sum = 0.0;
      for (int j = 0; j < n; ++j)
        for (int i = 0; i < n; ++i) {
          // An n-rooks pattern: all n^2 samples differ in x and in y, so a nearly axis-parallel
          // edge moves the pixel value in steps of 1/n^2 rather than 1/n (a regular n x n grid
          // quantizes such edges to 1/n px, which biased the detected corners by up to 0.1 px).
          const double a = (i + (j + 0.5) / n) / n, b = (j + (i + 0.5) / n) / n;
          sum += level_at((1.0 - b) * ((1.0 - a) * n00 + a * n10) + b * ((1.0 - a) * n01 + a * n11));
        }
      pixel = sum / (n * n);
    }
  if (options.blur_sigma_px > 0.0) GaussianBlur(width, height, options.blur_sigma_px, &image);

  FrameBuffer out(width, height);
  NormalNoise noise(options.seed);
  for (size_t i = 0; i < image.size(); ++i) {
    double value = image[i];
    if (options.noise_sigma > 0.0) value += options.noise_sigma * noise.Next();
    out.pixels[i] = static_cast<uint8_t>(std::clamp(std::lround(value), 0L, 255L));
  }
  return out;
}

}  // namespace irmocap
