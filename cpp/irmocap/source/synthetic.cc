#include "irmocap/source/synthetic.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>

#include "irmocap/util/check.h"

namespace irmocap {
namespace {

constexpr size_t kNoiseTableSize = size_t{1} << 20;

uint64_t Mix(uint64_t x) {  // splitmix64 finalizer: decorrelates seeds
  x += 0x9e3779b97f4a7c15ULL;
  x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ULL;
  x = (x ^ (x >> 27)) * 0x94d049bb133111ebULL;
  return x ^ (x >> 31);
}

// Shortest distance between segments [p0,p1] and [q0,q1].
double SegmentSegmentDistance(const Vec3d& p0, const Vec3d& p1, const Vec3d& q0, const Vec3d& q1) {
  const Vec3d d1 = p1 - p0, d2 = q1 - q0, r = p0 - q0;
  const double a = glm::dot(d1, d1), e = glm::dot(d2, d2), f = glm::dot(d2, r);
  double s = 0.0, t = 0.0;
  if (a <= 1e-12 && e <= 1e-12) return glm::length(r);
  if (a <= 1e-12) {
    t = std::clamp(f / e, 0.0, 1.0);
  } else {
    const double c = glm::dot(d1, r);
    if (e <= 1e-12) {
      s = std::clamp(-c / a, 0.0, 1.0);
    } else {
      const double b = glm::dot(d1, d2), denom = a * e - b * b;
      s = denom > 1e-12 ? std::clamp((b * f - c * e) / denom, 0.0, 1.0) : 0.0;
      t = (b * s + f) / e;
      if (t < 0.0) {
        t = 0.0;
        s = std::clamp(-c / a, 0.0, 1.0);
      } else if (t > 1.0) {
        t = 1.0;
        s = std::clamp((b - c) / a, 0.0, 1.0);
      }
    }
  }
  return glm::length((p0 + d1 * s) - (q0 + d2 * t));
}

}  // namespace

const char* ToString(BlobState state) {
  switch (state) {
    case BlobState::kVisible: return "visible";
    case BlobState::kOccludedByBody: return "occluded_by_body";
    case BlobState::kHiddenByMarker: return "hidden_by_marker";
    case BlobState::kDropped: return "dropped";
    case BlobState::kOutsideImage: return "outside_image";
    case BlobState::kAbsent: return "absent";
  }
  return "unknown";
}

void SyntheticOptions::Check() const {
  IRMOCAP_THROW_CHECK(marker_diameter_mm > 0.0) << "SyntheticOptions.marker_diameter_mm must be positive";
  IRMOCAP_THROW_CHECK(psf_sigma_px > 0.0) << "SyntheticOptions.psf_sigma_px must be positive";
  IRMOCAP_THROW_CHECK(marker_peak > 0.0 && marker_peak <= 255.0) << "SyntheticOptions.marker_peak must be in (0, 255]";
  IRMOCAP_THROW_CHECK(marker_peak_jitter >= 0.0 && marker_peak_jitter < 1.0)
      << "SyntheticOptions.marker_peak_jitter must be in [0, 1)";
  IRMOCAP_THROW_CHECK(background_level >= 0.0 && background_level < 255.0)
      << "SyntheticOptions.background_level must be in [0, 255)";
  IRMOCAP_THROW_CHECK(read_noise_sigma >= 0.0 && shot_noise_gain >= 0.0) << "noise parameters must not be negative";
  IRMOCAP_THROW_CHECK(glints_per_camera >= 0) << "SyntheticOptions.glints_per_camera must not be negative";
  IRMOCAP_THROW_CHECK(drop_probability >= 0.0 && drop_probability <= 1.0)
      << "SyntheticOptions.drop_probability must be in [0, 1]";
}

SyntheticRenderer::SyntheticRenderer(Rig rig, SyntheticOptions options) : rig_(std::move(rig)), options_(options) {
  options_.Check();
  IRMOCAP_THROW_CHECK(rig_.size() > 0) << "the simulator needs a rig with at least one camera";
  std::mt19937_64 rng(Mix(options_.seed));
  std::normal_distribution<float> normal(0.0f, 1.0f);
  noise_table_.resize(kNoiseTableSize);
  for (float& v : noise_table_) v = normal(rng);
  glints_.resize(rig_.size());
  for (size_t c = 0; c < rig_.size(); ++c) {
    std::mt19937_64 glint_rng(Mix(options_.seed ^ Mix(1000 + c)));
    std::uniform_real_distribution<double> u(0.0, 1.0);
    const CameraModel& m = rig_[c].model;
    for (int g = 0; g < options_.glints_per_camera; ++g) {
      glints_[c].push_back({Vec2d(5.0 + u(glint_rng) * (m.width - 10.0), 5.0 + u(glint_rng) * (m.height - 10.0)),
                            0.7 + 0.8 * u(glint_rng), 120.0 + 100.0 * u(glint_rng)});
    }
  }
}

void SyntheticRenderer::Render(uint64_t frame_index, const std::vector<Vec3d>& markers,
                               const std::vector<Capsule>& occluders, const std::vector<FrameBuffer*>& images,
                               std::vector<std::vector<BlobTruth>>* truth) {
  IRMOCAP_THROW_CHECK(images.size() == rig_.size())
      << "Render needs one image per rig camera: " << images.size() << " given, " << rig_.size() << " cameras";
  if (marker_gain_.size() < markers.size()) {
    std::mt19937_64 rng(Mix(options_.seed ^ 0x5eed));
    std::uniform_real_distribution<double> u(-1.0, 1.0);
    marker_gain_.clear();
    for (size_t i = 0; i < markers.size(); ++i) marker_gain_.push_back(1.0 + options_.marker_peak_jitter * u(rng));
  }
  const double marker_radius_mm = 0.5 * options_.marker_diameter_mm;
  for (size_t c = 0; c < rig_.size(); ++c) {
    const Camera& camera = rig_[c];
    IRMOCAP_THROW_CHECK(images[c] != nullptr && images[c]->width == camera.model.width &&
                        images[c]->height == camera.model.height)
        << "image " << c << " does not match rig camera '" << camera.name << "'";
    std::vector<BlobTruth>& blobs = truth ? (truth->resize(rig_.size()), (*truth)[c]) : scratch_truth_;
    blobs.clear();
    const Vec3d center = camera.CenterInWorld();
    std::mt19937_64 drop_rng(Mix(options_.seed ^ Mix(frame_index * 131 + c)));
    std::uniform_real_distribution<double> u01(0.0, 1.0);
    for (size_t i = 0; i < markers.size(); ++i) {
      BlobTruth blob;
      blob.marker = static_cast<int>(i);
      const Vec3d& x = markers[i];
      const bool drop = options_.drop_probability > 0.0 && u01(drop_rng) < options_.drop_probability;
      if (!(std::isfinite(x.x) && std::isfinite(x.y) && std::isfinite(x.z))) {
        blob.state = BlobState::kAbsent;
        blobs.push_back(blob);
        continue;
      }
      blob.depth_mm = camera.DepthOf(x);
      blob.pixel = camera.ProjectWorld(x);
      blob.radius_px = blob.depth_mm > 0.0 ? camera.model.fx * marker_radius_mm / blob.depth_mm : 0.0;
      if (blob.depth_mm <= marker_radius_mm || !camera.model.InImage(blob.pixel, -blob.radius_px)) {
        blob.state = BlobState::kOutsideImage;
      } else {
        blob.state = BlobState::kVisible;
        // Body proxy: the sight line from the camera to the marker's near surface.
        const Vec3d toward = glm::normalize(x - center);
        const Vec3d near_surface = x - toward * marker_radius_mm;
        for (const Capsule& capsule : occluders) {
          if (capsule.radius_mm <= 0.0) continue;
          if (SegmentSegmentDistance(center, near_surface, capsule.p0, capsule.p1) < capsule.radius_mm) {
            blob.state = BlobState::kOccludedByBody;
            break;
          }
        }
        if (blob.state == BlobState::kVisible && drop) blob.state = BlobState::kDropped;
      }
      blobs.push_back(blob);
    }
    // A marker entirely covered by a nearer marker's disc is not seen.
    for (BlobTruth& a : blobs) {
      if (a.state != BlobState::kVisible) continue;
      for (const BlobTruth& b : blobs) {
        if (&a == &b || b.state != BlobState::kVisible || b.depth_mm >= a.depth_mm) continue;
        if (glm::length(a.pixel - b.pixel) + a.radius_px <= b.radius_px) {
          a.state = BlobState::kHiddenByMarker;
          break;
        }
      }
    }
    for (const Glint& glint : glints_[c]) {
      BlobTruth blob;
      blob.marker = -1;
      blob.pixel = glint.pixel;
      blob.radius_px = glint.radius_px;
      blob.state = BlobState::kVisible;
      blobs.push_back(blob);
    }
    for (BlobTruth& a : blobs) {
      a.min_gap_px = std::numeric_limits<double>::infinity();
      a.nearest_marker = -2;
      if (a.state != BlobState::kVisible) continue;
      for (const BlobTruth& b : blobs) {
        if (&a == &b || b.state != BlobState::kVisible) continue;
        const double gap = glm::length(a.pixel - b.pixel) - a.radius_px - b.radius_px;
        if (gap < a.min_gap_px) {
          a.min_gap_px = gap;
          a.nearest_marker = b.marker;
        }
      }
    }
    RenderCamera(c, frame_index, blobs, *images[c]);
  }
}

void SyntheticRenderer::RenderCamera(size_t camera, uint64_t frame_index, std::vector<BlobTruth>& blobs,
                                     FrameBuffer& image) {
  const int w = image.width, h = image.height;
  signal_.assign(static_cast<size_t>(w) * static_cast<size_t>(h), 0.0f);
  const double sigma = options_.psf_sigma_px;
  const double inv_sqrt2_sigma = 1.0 / (std::sqrt(2.0) * sigma);
  for (const BlobTruth& blob : blobs) {
    if (blob.state != BlobState::kVisible) continue;
    double peak = options_.marker_peak;
    double radius = blob.radius_px;
    if (blob.marker >= 0) {
      peak *= marker_gain_[static_cast<size_t>(blob.marker)];
    } else {
      peak = glints_[camera][0].peak;
      for (const Glint& g : glints_[camera])
        if (g.pixel == blob.pixel) peak = g.peak;
    }
    const double reach = radius + 4.0 * sigma + 1.0;
    const int x0 = std::max(0, static_cast<int>(std::floor(blob.pixel.x - reach)));
    const int x1 = std::min(w - 1, static_cast<int>(std::ceil(blob.pixel.x + reach)));
    const int y0 = std::max(0, static_cast<int>(std::floor(blob.pixel.y - reach)));
    const int y1 = std::min(h - 1, static_cast<int>(std::ceil(blob.pixel.y + reach)));
    for (int y = y0; y <= y1; ++y) {
      for (int x = x0; x <= x1; ++x) {
        // Pixel integration with 3x3 sub-samples of disc (x) Gaussian, edge profile erfc.
        double sum = 0.0;
        for (int sy = -1; sy <= 1; ++sy) {
          for (int sx = -1; sx <= 1; ++sx) {
            const double dx = x + sx / 3.0 - blob.pixel.x, dy = y + sy / 3.0 - blob.pixel.y;
            const double d = std::sqrt(dx * dx + dy * dy);
            sum += 0.5 * std::erfc((d - radius) * inv_sqrt2_sigma);
          }
        }
        float& s = signal_[static_cast<size_t>(y) * static_cast<size_t>(w) + static_cast<size_t>(x)];
        s = std::max(s, static_cast<float>(peak * sum / 9.0));
      }
    }
  }
  const uint64_t offset = Mix(options_.seed ^ Mix(frame_index * 977 + camera)) % kNoiseTableSize;
  const uint64_t stride = 1 + 2 * (Mix(frame_index + 7 * camera) % 64);  // odd: visits the table differently per frame
  uint64_t k = offset;
  const float read_var = static_cast<float>(options_.read_noise_sigma * options_.read_noise_sigma);
  const float shot_gain = static_cast<float>(options_.shot_noise_gain);
  const float background = static_cast<float>(options_.background_level);
  uint8_t* out = image.data();
  const size_t n = signal_.size();
  for (size_t i = 0; i < n; ++i) {
    const float s = signal_[i];
    const float noise_sigma = std::sqrt(read_var + shot_gain * s);
    const float v = background + s + noise_sigma * noise_table_[k];
    k = (k + stride) & (kNoiseTableSize - 1);
    out[i] = static_cast<uint8_t>(std::clamp(std::lround(v), 0L, 255L));
  }
}

void SyntheticScene::Check() const {
  IRMOCAP_THROW_CHECK(fps > 0.0) << "SyntheticScene.fps must be positive";
  IRMOCAP_THROW_CHECK(!markers_in_world.empty()) << "SyntheticScene has no frames";
  IRMOCAP_THROW_CHECK(occluders.empty() || occluders.size() == markers_in_world.size())
      << "SyntheticScene.occluders must be empty or have one entry per frame (" << markers_in_world.size() << ")";
}

SyntheticSource::SyntheticSource(Rig rig, SyntheticScene scene, SyntheticOptions options,
                                 SourceOptions source_options)
    : FrameSource(source_options), renderer_(std::move(rig), options), scene_(std::move(scene)) {
  scene_.Check();
}

SyntheticSource::~SyntheticSource() { Close(); }

void SyntheticSource::OpenImpl() {
  cameras_.clear();
  for (const Camera& camera : renderer_.rig().cameras())
    cameras_.push_back({camera.name, camera.model.width, camera.model.height});
}

bool SyntheticSource::ProduceNext(uint64_t index, FrameSet& set, std::vector<std::shared_ptr<FrameBuffer>>& buffers) {
  if (index >= scene_.markers_in_world.size()) return false;
  targets_.resize(buffers.size());
  for (size_t c = 0; c < buffers.size(); ++c) targets_[c] = buffers[c].get();
  static const std::vector<Capsule> kNoOccluders;
  renderer_.Render(index, scene_.markers_in_world[index], scene_.occluders.empty() ? kNoOccluders : scene_.occluders[index],
                   targets_, nullptr);
  const auto t_ns = static_cast<int64_t>(std::llround(static_cast<double>(index) * 1e9 / scene_.fps));
  for (Frame& frame : set.frames) {
    frame.timestamp_ns = t_ns;
    frame.valid = true;
  }
  return true;
}

}  // namespace irmocap
