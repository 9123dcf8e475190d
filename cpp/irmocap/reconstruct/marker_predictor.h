#pragma once
// Where the markers will be (issue 15, item 2): the confirmed 3D markers of the previous frames,
// followed by nearest-neighbour association and predicted at constant velocity, projected into
// each camera. The detector uses the projections to tell how many markers a merged blob holds
// (one marker partly behind a limb or blooming, or several touching) and where to start them.
//
// A track needs two frames before it predicts (a velocity), and is dropped after
// `max_missed_frames` frames without a marker near its prediction. No allocation per frame once
// the track list has grown to the scene's size.
#include <cstdint>
#include <vector>

#include "irmocap/camera/rig.h"
#include "irmocap/reconstruct/reconstructor.h"

namespace irmocap {

// One track's prediction, and for how many frames in a row it has been continued along a ray.
struct TrackPrediction {
  Vec3d position_mm{0.0};
  int continued_frames = 0;
  // How far its last step strayed from the step before (mm): what constant velocity got wrong
  // last time, the scale of this prediction's own error.
  double last_step_change_mm = 0.0;
};

struct MarkerPredictorOptions {
  double gate_mm = 40.0;        // a marker farther than this from a track's prediction starts a new track
  int max_missed_frames = 2;    // frames a track may go without a marker before it is dropped
  double max_gap_s = 0.1;       // a longer pause between frames (a seek, a stall) forgets every track
  void Check() const;           // throws std::invalid_argument naming the field
};

class MarkerPredictor {
 public:
  explicit MarkerPredictor(MarkerPredictorOptions options = {});

  // Follows the confirmed (and continued, MarkerStatus::kPredicted) markers of the frame taken
  // at `t_ns` (mid-exposure).
  void Update(const Reconstruction& reconstruction, int64_t t_ns);
  // Predicted positions (world mm) at `t_ns` of the tracks that have a velocity.
  void Predict(int64_t t_ns, std::vector<TrackPrediction>* tracks) const;
  // The predictions in `camera`'s image (distorted pixels): those in front of it and inside it.
  void PredictInImage(int64_t t_ns, const Camera& camera, std::vector<Vec2d>* pixels) const;
  void Reset();
  size_t NumTracks() const { return tracks_.size(); }

 private:
  struct Track {
    Vec3d position{0.0};   // at last_t_ns
    Vec3d velocity{0.0};   // mm/s
    int64_t last_t_ns = 0;
    int seen = 0;          // frames with a marker
    int missed = 0;        // consecutive frames without one
    int continued = 0;     // consecutive frames its marker was continued along a ray (kPredicted)
    double step_change_mm = 1e9;  // |velocity change| x frame interval at the last update (unknown: huge)
  };
  Vec3d PredictTrack(const Track& track, int64_t t_ns) const;

  MarkerPredictorOptions options_;
  std::vector<Track> tracks_;
  int64_t last_t_ns_ = 0;
  bool has_frame_ = false;
  // Scratch (kept for its capacity).
  std::vector<Vec3d> predicted_;
  std::vector<int32_t> marker_of_track_;
  std::vector<uint8_t> marker_taken_;
  struct Candidate {
    double distance_sq;
    int32_t track, marker;
  };
  std::vector<Candidate> candidates_;
};

}  // namespace irmocap
