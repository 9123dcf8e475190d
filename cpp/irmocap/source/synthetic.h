#pragma once
// The simulator: renders realistic IR camera images of spherical markers with known truth.
//
// Each visible marker becomes a disc of radius  fx * (diameter/2) / depth  pixels at its
// (distorted) projection, blurred by a Gaussian point spread and integrated over each pixel
// (3x3 sub-samples), on a dark background with read noise and shot noise. Overlapping markers
// combine by maximum (the nearer sphere covers the farther one). Markers can be hidden by a
// body proxy (capsules), by a nearer marker, dropped at random, or fall outside the image.
// Static background glints (specular reflections) can be added per camera.
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "irmocap/camera/rig.h"
#include "irmocap/source/frame.h"
#include "irmocap/source/frame_source.h"

namespace irmocap {

// A capsule (segment p0-p1 swept by a sphere of radius_mm) of the body proxy; radius 0 = unused.
struct Capsule {
  Vec3d p0{0.0}, p1{0.0};
  double radius_mm = 0.0;
};

struct SyntheticOptions {
  double marker_diameter_mm = 14.0;
  double psf_sigma_px = 0.5;        // optical blur
  double marker_peak = 220.0;       // grey levels above background at the centre of a large blob
  double marker_peak_jitter = 0.1;  // per-marker relative variation of the peak (retro-reflectance)
  double background_level = 10.0;
  double read_noise_sigma = 1.5;    // grey levels
  double shot_noise_gain = 0.15;    // shot noise variance = gain * signal
  int glints_per_camera = 0;        // static specular glints
  double drop_probability = 0.0;    // each marker in each camera and frame, independently
  uint64_t seed = 1;

  // Real-image effects (issue 15). Each is off by default; the values it takes when on follow
  // what IR motion-capture cameras show. marker_peak above 255 saturates (flat-topped blobs).
  bool partial_occlusion = false;   // the body proxy hides the part of a disc behind it (a crescent), not only whole markers
  double exposure_s = 0.0;          // motion blur over the exposure (IR mocap: 0.25-1 ms; needs the markers' velocities)
  double bloom_fraction = 0.0;      // a halo around every blob, its peak this fraction of the blob's (flare, blooming; ~0.1)
  double bloom_sigma_px = 2.5;      // the halo's width
  int strobes_per_camera = 0;       // another camera's strobe ring in view: a large, saturated, static blob
  int hot_pixels_per_camera = 0;    // stuck bright pixels
  double vignetting = 0.0;          // brightness lost at the image corners: gain 1 - v (r / r_corner)^2 (~0.3)

  void Check() const;  // throws std::invalid_argument
};

enum class BlobState : int {
  kVisible = 0,
  kOccludedByBody = 1,
  kHiddenByMarker = 2,  // entirely covered by a nearer marker
  kDropped = 3,
  kOutsideImage = 4,    // outside the image or behind the camera
  kAbsent = 5,          // no 3D position in this frame (NaN)
};
const char* ToString(BlobState state);

// What the simulator put into one camera image for one marker (or glint: marker = -1).
struct BlobTruth {
  int marker = -1;
  Vec2d pixel{0.0};        // distorted pixel position of the marker centre
  double radius_px = 0.0;
  double depth_mm = 0.0;
  BlobState state = BlobState::kAbsent;
  double visible_fraction = 1.0;  // of the disc (partial_occlusion: < 1 where the body hides part of it)
  // Edge-to-edge distance (px) to the nearest other visible blob or glint in this image;
  // negative when the discs overlap (the detector sees one merged blob). +inf if alone.
  double min_gap_px = 0.0;
  int nearest_marker = -2;  // marker (-1 glint) of that nearest blob; -2 if none
};

class SyntheticRenderer {
 public:
  SyntheticRenderer(Rig rig, SyntheticOptions options);

  // Renders frame `frame_index` of all cameras into `images` (one per rig camera, sized to
  // match) and, if `truth` is not null, fills truth[camera] with one entry per marker and glint.
  // `markers_in_world`: NaN coordinates mark an absent marker. Deterministic in (seed, frame).
  // `velocities_mm_s` (one per marker, or empty: still) blur the markers over the exposure
  // (options.exposure_s); the truth is the mid-exposure position.
  void Render(uint64_t frame_index, const std::vector<Vec3d>& markers_in_world, const std::vector<Capsule>& occluders,
              const std::vector<FrameBuffer*>& images, std::vector<std::vector<BlobTruth>>* truth,
              const std::vector<Vec3d>& velocities_mm_s = {});

  const Rig& rig() const { return rig_; }
  const SyntheticOptions& options() const { return options_; }

 private:
  struct Glint {  // (and strobes)
    Vec2d pixel;
    double radius_px;
    double peak;
  };
  // Per blob of the camera being rendered: half the image motion over the exposure, and the
  // occluders to test each pixel against (partial occlusion).
  struct BlobExtras {
    Vec2d half_motion_px{0.0};
    bool partly_hidden = false;
  };
  void RenderCamera(size_t camera, uint64_t frame_index, std::vector<BlobTruth>& blobs, FrameBuffer& image);
  // Whether the sight line from camera `camera` to the point of marker `x`'s sphere seen at
  // image offset `offset_px` from its centre is blocked by an occluder.
  bool HiddenAt(size_t camera, const Vec3d& x, const Vec2d& offset_px, double depth_mm) const;

  Rig rig_;
  SyntheticOptions options_;
  std::vector<float> noise_table_;            // N(0,1) samples, reused with per-frame offsets
  std::vector<std::vector<Glint>> glints_;    // per camera: glints, then strobes
  std::vector<std::vector<std::pair<int, int>>> hot_pixels_;  // per camera
  std::vector<BlobExtras> extras_;            // per blob of the camera being rendered
  const std::vector<Capsule>* occluders_ = nullptr;  // of the frame being rendered
  const std::vector<Vec3d>* markers_ = nullptr;
  std::vector<double> marker_gain_;           // per marker peak factor (grown on demand)
  std::vector<float> signal_;                 // per-pixel blob signal scratch (one camera)
  std::vector<BlobTruth> scratch_truth_;
};

// Per-frame input of a synthetic session.
struct SyntheticScene {
  double fps = 100.0;
  std::vector<std::vector<Vec3d>> markers_in_world;  // [frame][marker], NaN = absent
  std::vector<std::vector<Capsule>> occluders;       // [frame][k]; may be empty
  std::vector<std::string> marker_names;             // optional, for the truth files
  void Check() const;
  // Each marker's velocity at `frame` (mm/s, central differences; 0 where a neighbour is absent).
  void VelocitiesAt(size_t frame, std::vector<Vec3d>* velocities_mm_s) const;
};

// A frame source that renders a scene on the fly (no files): timestamps are index / fps.
class SyntheticSource : public FrameSource {
 public:
  SyntheticSource(Rig rig, SyntheticScene scene, SyntheticOptions options, SourceOptions source_options = {});
  ~SyntheticSource() override;
  std::optional<uint64_t> FrameCount() const override { return scene_.markers_in_world.size(); }
  double NominalFps() const override { return scene_.fps; }
  std::optional<Rig> OwnRig() const override { return rig(); }
  std::string Describe() const override { return "synthetic source"; }
  bool IsSeekable() const override { return true; }
  const Rig& rig() const { return renderer_.rig(); }

 protected:
  void OpenImpl() override;
  bool ProduceNext(uint64_t index, FrameSet& set, std::vector<std::shared_ptr<FrameBuffer>>& buffers) override;

 private:
  SyntheticRenderer renderer_;
  SyntheticScene scene_;
  std::vector<FrameBuffer*> targets_;
  std::vector<Vec3d> velocities_;
};

}  // namespace irmocap
