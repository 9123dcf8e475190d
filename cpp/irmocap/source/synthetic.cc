#include "irmocap/source/synthetic.h"

#include <algorithm>
#include <array>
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
  IRMOCAP_THROW_CHECK(marker_peak > 0.0 && marker_peak <= 4000.0)
      << "SyntheticOptions.marker_peak must be in (0, 4000] (above 255 the blobs saturate)";
  IRMOCAP_THROW_CHECK(marker_peak_jitter >= 0.0 && marker_peak_jitter < 1.0)
      << "SyntheticOptions.marker_peak_jitter must be in [0, 1)";
  IRMOCAP_THROW_CHECK(background_level >= 0.0 && background_level < 255.0)
      << "SyntheticOptions.background_level must be in [0, 255)";
  IRMOCAP_THROW_CHECK(read_noise_sigma >= 0.0 && shot_noise_gain >= 0.0) << "noise parameters must not be negative";
  IRMOCAP_THROW_CHECK(glints_per_camera >= 0) << "SyntheticOptions.glints_per_camera must not be negative";
  IRMOCAP_THROW_CHECK(drop_probability >= 0.0 && drop_probability <= 1.0)
      << "SyntheticOptions.drop_probability must be in [0, 1]";
  IRMOCAP_THROW_CHECK(exposure_s >= 0.0 && exposure_s <= 0.1) << "SyntheticOptions.exposure_s must be in [0, 0.1] s";
  IRMOCAP_THROW_CHECK(bloom_fraction >= 0.0 && bloom_fraction <= 1.0) << "SyntheticOptions.bloom_fraction must be in [0, 1]";
  IRMOCAP_THROW_CHECK(bloom_sigma_px > 0.0 && bloom_sigma_px <= 20.0) << "SyntheticOptions.bloom_sigma_px must be in (0, 20]";
  IRMOCAP_THROW_CHECK(strobes_per_camera >= 0 && hot_pixels_per_camera >= 0)
      << "SyntheticOptions.strobes_per_camera and hot_pixels_per_camera must not be negative";
  IRMOCAP_THROW_CHECK(vignetting >= 0.0 && vignetting < 1.0) << "SyntheticOptions.vignetting must be in [0, 1)";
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
    // Another camera's strobe ring: a large disc, far brighter than the sensor's range.
    for (int g = 0; g < options_.strobes_per_camera; ++g) {
      glints_[c].push_back({Vec2d(20.0 + u(glint_rng) * (m.width - 40.0), 20.0 + u(glint_rng) * (m.height - 40.0)),
                            5.0 + 5.0 * u(glint_rng), 600.0 + 400.0 * u(glint_rng)});
    }
    hot_pixels_.emplace_back();
    for (int g = 0; g < options_.hot_pixels_per_camera; ++g) {
      hot_pixels_[c].emplace_back(static_cast<int>(u(glint_rng) * (m.width - 1)), static_cast<int>(u(glint_rng) * (m.height - 1)));
    }
  }
}

bool SyntheticRenderer::HiddenAt(size_t camera, const Vec3d& x, const Vec2d& offset_px, double depth_mm) const {
  const Camera& cam = rig_[camera];
  const Vec3d center = cam.CenterInWorld();
  // The sphere's point seen at that offset, approximated on the plane through its front at
  // the marker's depth (the disc is small: the local tilt of the lens does not matter).
  const Mat3d world_from_cam = glm::transpose(cam.cam_from_world.rotation);
  const double marker_radius_mm = 0.5 * options_.marker_diameter_mm;
  const Vec3d shift_in_cam(offset_px.x / cam.model.fx * depth_mm, offset_px.y / cam.model.fy * depth_mm, 0.0);
  const Vec3d toward = glm::normalize(x - center);
  const Vec3d seen = x + world_from_cam * shift_in_cam - toward * marker_radius_mm;
  for (const Capsule& capsule : *occluders_) {
    if (capsule.radius_mm <= 0.0) continue;
    if (SegmentSegmentDistance(center, seen, capsule.p0, capsule.p1) < capsule.radius_mm) return true;
  }
  return false;
}

void SyntheticRenderer::Render(uint64_t frame_index, const std::vector<Vec3d>& markers,
                               const std::vector<Capsule>& occluders, const std::vector<FrameBuffer*>& images,
                               std::vector<std::vector<BlobTruth>>* truth, const std::vector<Vec3d>& velocities_mm_s) {
  IRMOCAP_THROW_CHECK(images.size() == rig_.size())
      << "Render needs one image per rig camera: " << images.size() << " given, " << rig_.size() << " cameras";
  IRMOCAP_THROW_CHECK(velocities_mm_s.empty() || velocities_mm_s.size() == markers.size())
      << "Render: velocities_mm_s needs one velocity per marker (" << markers.size() << "), got " << velocities_mm_s.size();
  occluders_ = &occluders;
  markers_ = &markers;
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
      } else if (!options_.partial_occlusion) {
        blob.state = BlobState::kVisible;
        // Body proxy: the sight line from the camera to the marker's near surface.
        if (HiddenAt(c, x, Vec2d(0.0), blob.depth_mm)) blob.state = BlobState::kOccludedByBody;
        if (blob.state == BlobState::kVisible && drop) blob.state = BlobState::kDropped;
      } else {
        // Body proxy, per part of the disc: the share of 7 x 7 samples over it that the body
        // does not hide (the pixels themselves are tested again while rendering).
        int seen = 0, total = 0;
        for (int sy = -3; sy <= 3; ++sy) {
          for (int sx = -3; sx <= 3; ++sx) {
            const Vec2d offset = Vec2d(sx, sy) * (blob.radius_px / 3.0);
            if (glm::dot(offset, offset) > blob.radius_px * blob.radius_px) continue;
            ++total;
            seen += !HiddenAt(c, x, offset, blob.depth_mm);
          }
        }
        blob.visible_fraction = total > 0 ? static_cast<double>(seen) / total : 0.0;
        blob.state = seen == 0 ? BlobState::kOccludedByBody : (drop ? BlobState::kDropped : BlobState::kVisible);
      }
      blobs.push_back(blob);
    }
    extras_.assign(blobs.size(), BlobExtras{});
    for (size_t i = 0; i < blobs.size(); ++i) {
      BlobTruth& b = blobs[i];
      if (b.state != BlobState::kVisible) continue;
      extras_[i].partly_hidden = b.visible_fraction < 1.0;
      if (options_.exposure_s > 0.0 && !velocities_mm_s.empty()) {
        const Vec3d half_path = velocities_mm_s[i] * (0.5 * options_.exposure_s);
        const Vec3d& x = markers[i];
        if (camera.DepthOf(x - half_path) > 0.0 && camera.DepthOf(x + half_path) > 0.0)
          extras_[i].half_motion_px = 0.5 * (camera.ProjectWorld(x + half_path) - camera.ProjectWorld(x - half_path));
      }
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
  // The image's pixels within `reach` of `centre` (inclusive bounds x0, x1, y0, y1).
  auto pixels_within = [w, h](const Vec2d& centre, double reach) {
    return std::array<int, 4>{std::max(0, static_cast<int>(std::floor(centre.x - reach))),
                              std::min(w - 1, static_cast<int>(std::ceil(centre.x + reach))),
                              std::max(0, static_cast<int>(std::floor(centre.y - reach))),
                              std::min(h - 1, static_cast<int>(std::ceil(centre.y + reach)))};
  };
  auto peak_of = [&](const BlobTruth& blob) {
    if (blob.marker >= 0) return options_.marker_peak * marker_gain_[static_cast<size_t>(blob.marker)];
    double peak = glints_[camera][0].peak;
    for (const Glint& g : glints_[camera])
      if (g.pixel == blob.pixel) peak = g.peak;
    return peak;
  };
  for (size_t i = 0; i < blobs.size(); ++i) {
    const BlobTruth& blob = blobs[i];
    if (blob.state != BlobState::kVisible) continue;
    const BlobExtras extras = i < extras_.size() ? extras_[i] : BlobExtras{};
    const double peak = peak_of(blob);
    const double radius = blob.radius_px;
    // Motion blur: the disc at evenly spaced positions over the exposure, at most 0.5 px apart.
    const double motion_px = 2.0 * glm::length(extras.half_motion_px);
    const int positions = std::clamp(static_cast<int>(std::ceil(motion_px / 0.5)) + 1, 1, 64);
    const auto [x0, x1, y0, y1] = pixels_within(blob.pixel, radius + 4.0 * sigma + 1.0 + 0.5 * motion_px);
    for (int y = y0; y <= y1; ++y) {
      for (int x = x0; x <= x1; ++x) {
        // Pixel integration with 3x3 sub-samples of disc (x) Gaussian, edge profile erfc.
        double sum = 0.0;
        for (int sy = -1; sy <= 1; ++sy) {
          for (int sx = -1; sx <= 1; ++sx) {
            const Vec2d sample(x + sx / 3.0, y + sy / 3.0);
            if (extras.partly_hidden && HiddenAt(camera, (*markers_)[static_cast<size_t>(blob.marker)],
                                                 sample - blob.pixel, blob.depth_mm))
              continue;  // the body lies in front of this part of the marker
            for (int t = 0; t < positions; ++t) {
              const double along = positions == 1 ? 0.0 : 2.0 * t / (positions - 1) - 1.0;  // -1 .. 1
              const Vec2d d = sample - (blob.pixel + along * extras.half_motion_px);
              sum += 0.5 * std::erfc((std::sqrt(glm::dot(d, d)) - radius) * inv_sqrt2_sigma);
            }
          }
        }
        float& s = signal_[static_cast<size_t>(y) * static_cast<size_t>(w) + static_cast<size_t>(x)];
        s = std::max(s, static_cast<float>(peak * sum / (9.0 * positions)));
      }
    }
  }
  if (options_.bloom_fraction > 0.0) {  // halos add up, on top of the discs
    const double bs = options_.bloom_sigma_px;
    for (const BlobTruth& blob : blobs) {
      if (blob.state != BlobState::kVisible) continue;
      const double amplitude = options_.bloom_fraction * std::min(peak_of(blob), 1000.0);
      const auto [x0, x1, y0, y1] = pixels_within(blob.pixel, blob.radius_px + 4.0 * bs);
      for (int y = y0; y <= y1; ++y) {
        for (int x = x0; x <= x1; ++x) {
          const double d = std::max(0.0, glm::length(Vec2d(x, y) - blob.pixel) - blob.radius_px);
          signal_[static_cast<size_t>(y) * static_cast<size_t>(w) + static_cast<size_t>(x)] +=
              static_cast<float>(amplitude * std::exp(-0.5 * d * d / (bs * bs)));
        }
      }
    }
  }
  for (const auto& [x, y] : hot_pixels_[camera]) signal_[static_cast<size_t>(y) * static_cast<size_t>(w) + static_cast<size_t>(x)] += 1000.0f;

  const uint64_t offset = Mix(options_.seed ^ Mix(frame_index * 977 + camera)) % kNoiseTableSize;
  const uint64_t stride = 1 + 2 * (Mix(frame_index + 7 * camera) % 64);  // odd: visits the table differently per frame
  uint64_t k = offset;
  const float read_var = static_cast<float>(options_.read_noise_sigma * options_.read_noise_sigma);
  const float shot_gain = static_cast<float>(options_.shot_noise_gain);
  const float background = static_cast<float>(options_.background_level);
  const CameraModel& model = rig_[camera].model;
  const double corner_sq = std::max(model.cx * model.cx, (w - model.cx) * (w - model.cx)) +
                           std::max(model.cy * model.cy, (h - model.cy) * (h - model.cy));
  const float vignetting = static_cast<float>(options_.vignetting / corner_sq);
  uint8_t* out = image.data();
  for (int y = 0; y < h; ++y) {
    const float dy = static_cast<float>(y - model.cy);
    for (int x = 0; x < w; ++x) {
      const size_t i = static_cast<size_t>(y) * static_cast<size_t>(w) + static_cast<size_t>(x);
      const float dx = static_cast<float>(x - model.cx);
      const float s = signal_[i] * (1.0f - vignetting * (dx * dx + dy * dy));  // the lens passes less light off axis
      const float noise_sigma = std::sqrt(read_var + shot_gain * s);
      const float v = background + s + noise_sigma * noise_table_[k];
      k = (k + stride) & (kNoiseTableSize - 1);
      out[i] = static_cast<uint8_t>(std::clamp(std::lround(v), 0L, 255L));
    }
  }
}

void SyntheticScene::Check() const {
  IRMOCAP_THROW_CHECK(fps > 0.0) << "SyntheticScene.fps must be positive";
  IRMOCAP_THROW_CHECK(!markers_in_world.empty()) << "SyntheticScene has no frames";
  IRMOCAP_THROW_CHECK(occluders.empty() || occluders.size() == markers_in_world.size())
      << "SyntheticScene.occluders must be empty or have one entry per frame (" << markers_in_world.size() << ")";
}

void SyntheticScene::VelocitiesAt(size_t frame, std::vector<Vec3d>* velocities_mm_s) const {
  const auto& now = markers_in_world.at(frame);
  velocities_mm_s->assign(now.size(), Vec3d(0.0));
  const size_t before = frame > 0 ? frame - 1 : frame, after = frame + 1 < markers_in_world.size() ? frame + 1 : frame;
  if (before == after) return;
  const double dt = static_cast<double>(after - before) / fps;
  auto valid = [](const Vec3d& p) { return std::isfinite(p.x) && std::isfinite(p.y) && std::isfinite(p.z); };
  for (size_t m = 0; m < now.size(); ++m) {
    if (m >= markers_in_world[before].size() || m >= markers_in_world[after].size()) continue;
    const Vec3d &a = markers_in_world[before][m], &b = markers_in_world[after][m];
    if (valid(a) && valid(b)) (*velocities_mm_s)[m] = (b - a) / dt;
  }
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
  velocities_.clear();
  if (renderer_.options().exposure_s > 0.0) scene_.VelocitiesAt(index, &velocities_);
  renderer_.Render(index, scene_.markers_in_world[index], scene_.occluders.empty() ? kNoOccluders : scene_.occluders[index],
                   targets_, nullptr, velocities_);
  const auto t_ns = static_cast<int64_t>(std::llround(static_cast<double>(index) * 1e9 / scene_.fps));
  for (Frame& frame : set.frames) {
    frame.timestamp_ns = t_ns;
    frame.valid = true;
  }
  return true;
}

}  // namespace irmocap
