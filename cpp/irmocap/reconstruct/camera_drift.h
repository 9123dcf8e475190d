#pragma once
// Camera drift while capturing (issue 19, item 4): has a camera moved since the take began?
//
// Every confirmed marker seen by >= 3 cameras is triangulated once per camera from the OTHER
// views (leave one out) and reprojected into the camera left out: the residual (its 2D point
// minus that projection, ideal pixels) shows that camera's own error, not smeared over the
// others as the full triangulation's residuals are. Per camera, the residuals of a block of
// take time (block_s) are summarised by the least-squares similarity that explains them:
//   r = t + [a -b; b a] d   (d: the point's normalized image coordinates)
// t is the image shift a turned camera (or one moved sideways) makes, a the scale a camera moved
// along its axis makes, b a roll about the axis. The first `baseline_blocks` blocks are the
// camera's baseline: its own mean parameters and how much they vary from block to block (no
// fitted constant: a rig with larger residuals has a larger baseline). A camera whose last
// `window_blocks` blocks differ from its baseline by more than `significance` standard errors in
// any parameter, by a change that moves its points more than one baseline residual's RMS, is
// a suspect. One moved camera also pulls the points it helps triangulate, so the others' residuals
// change too; what tells it apart is that the cameras left when IT is left out still agree with
// each other as well as they did at first (the leave-one-out triangulation's own residual), while
// those left when another is left out include it. The suspect whose rest agrees best is named,
// if its rest does not agree significantly worse than at first. A named camera is left out of the other cameras'
// triangulations from then on, and their windows start again.
//
// With 2 cameras no leave-one-out triangulation exists: a moved camera is not separable from the
// other. The pair's residuals (second camera, full triangulation) are watched the same way and a
// change names the rig inconsistent, no camera. So does a larger rig where no camera's rest
// agrees as at first for two windows' worth of blocks (two cameras moved at once).
//
// Cost: one small triangulation per view of each such marker (at most max_markers_per_frame
// markers a frame, in turn); no allocation per frame.
#include <cstdint>
#include <span>
#include <vector>

#include "irmocap/camera/rig.h"
#include "irmocap/reconstruct/reconstructor.h"

namespace irmocap {

struct CameraDriftOptions {
  double block_s = 0.25;       // take time per block of statistics
  int window_blocks = 4;       // the sliding window compared with the baseline (1 s)
  int baseline_blocks = 8;     // the first blocks with enough residuals (2 s): the baseline
  double significance = 6.0;   // standard errors of the window's difference from the baseline
  int min_block_samples = 20;  // a block with fewer residuals of a camera is not used for it
  double gate_px = 3.0;        // a leave-one-out residual larger than this is a mismatch, not drift
  // Markers watched per frame at most (0: all), taken in turn: the cost stays small with many
  // cameras and markers, and a block still gathers hundreds of residuals per camera.
  int max_markers_per_frame = 12;
  void Check() const;          // throws std::invalid_argument naming the field
};

enum class DriftState : uint8_t {
  kUntested = 0,  // too few markers seen by this camera and two others (yet)
  kLearning = 1,  // gathering its baseline
  kSteady = 2,    // watched, agrees with its baseline
  kDrifted = 3,   // moved since the baseline
};
const char* ToString(DriftState state);

struct CameraDriftStatus {
  DriftState state = DriftState::kUntested;
  double shift_px = 0.0;         // the last window's image shift |t - t_baseline|
  double significance = 0.0;     // the last window's largest large difference, in standard errors
  // How much worse the other cameras agree among themselves when this one is left out than they
  // did at first (standard errors): ~0 when this camera moved (the rest is still consistent),
  // large when another one did (it is among the rest).
  double rest_significance = 0.0;
  double baseline_rms_px = 0.0;  // RMS leave-one-out residual of the baseline
  double window_rms_px = 0.0;    // ... of the last window
  uint64_t samples = 0;          // leave-one-out residuals so far
  int64_t drifted_at_ns = -1;    // take time (frame timestamp) when named drifted
};

struct RigDriftStatus {
  std::vector<CameraDriftStatus> cameras;  // rig order
  bool pair_only = false;     // 2 cameras: the pair is watched, not each camera
  CameraDriftStatus pair;     // the pair's (pair_only)
  // The cameras stopped agreeing and no single camera explains it: the pair (pair_only), or
  // several cameras of a larger rig (more than one moved at once).
  bool inconsistent = false;
  int64_t inconsistent_at_ns = -1;
};

// What changed at one frame: the camera newly named drifted (-1 none), or the pair newly
// inconsistent.
struct DriftFinding {
  int camera = -1;
  bool rig_inconsistent = false;
  explicit operator bool() const { return camera >= 0 || rig_inconsistent; }
};

class CameraDriftMonitor {
 public:
  // Throws std::invalid_argument for a rig of fewer than 2 cameras or bad options.
  CameraDriftMonitor(Rig rig, CameraDriftOptions options = {});

  // One frame set taken at `t_ns`: its reconstruction and, per camera, the ideal (undistorted)
  // pixels that MarkerView::index refers to (NaN: a point not to use, e.g. a split marker).
  DriftFinding AddFrame(int64_t t_ns, const Reconstruction& reconstruction,
                        std::span<const std::vector<Vec2d>> points_px);
  // Forgets everything (the stream jumped): the baseline is learnt again.
  void Reset();
  const RigDriftStatus& status() const { return status_; }
  const Rig& rig() const { return rig_; }
  const CameraDriftOptions& options() const { return options_; }

 private:
  // Sums of the similarity's normal equations over some residuals.
  struct Sums {
    double ata[4][4];
    double atr[4];
    double rr;
    uint64_t n;
    double rest_sq;   // the other views' mean square residual in the leave-one-out triangulations
    double rest_sq2;  // ... its squares (the rest residual's own noise)
    void Clear();
    void Add(const Vec2d& d, const Vec2d& r, double rest_ms);
    void Accumulate(const Sums& other);
  };
  struct Params {
    double p[4];  // t_x, t_y, a, b (px)
  };
  struct Watch {  // one camera's (or the pair's) statistics
    Sums block;
    std::vector<Sums> window;  // ring of the last window_blocks blocks
    int window_count = 0, window_next = 0;
    Sums baseline_sums;
    std::vector<Params> baseline_blocks;  // the blocks' own parameters (their spread)
    std::vector<double> baseline_rest;    // the blocks' mean rest residual (its spread)
    int baseline_count = 0;
    Params baseline{};
    double baseline_variance[4] = {0, 0, 0, 0};  // of one block's parameters
    double baseline_rest_ms = 0.0, baseline_rest_variance = 0.0;  // the rest residual's, per block
    bool ready = false;
    double corner = 0.5;  // the image corner's distance from the principal point (normalized)
    bool compared = false;  // its window was compared with its baseline at the last block
  };
  void InitWatch(Watch& watch) const;
  void ResetWatch(Watch& watch, CameraDriftStatus& status) const;
  // Closes the current block of every watch; returns what was newly found.
  DriftFinding CloseBlock(int64_t t_ns);
  // Block into window/baseline; updates `status`; true if the window differs significantly.
  bool CloseWatch(Watch& watch, CameraDriftStatus& status) const;  // (sets watch.compared)
  static bool Solve(const Sums& sums, Params* params, double* variance);
  void AddLeaveOneOut(std::span<const MarkerView> views, std::span<const std::vector<Vec2d>> points_px);
  void AddPair(const Marker3D& marker, std::span<const MarkerView> views,
               std::span<const std::vector<Vec2d>> points_px);
  void AddResidual(Watch& watch, CameraDriftStatus& status, size_t camera, const Vec2d& observed_px,
                   const Vec3d& point_in_world, double rest_ms) const;

  Rig rig_;
  CameraDriftOptions options_;
  std::vector<Watch> watches_;  // per camera
  Watch pair_watch_;
  RigDriftStatus status_;
  bool has_block_ = false;
  int64_t block_start_ns_ = 0;
  size_t next_marker_ = 0;  // where this frame's turn of markers starts
  int unattributed_blocks_ = 0;  // blocks in a row with suspects none of which explains the change
  std::vector<Observation> observations_;  // scratch
};

}  // namespace irmocap
