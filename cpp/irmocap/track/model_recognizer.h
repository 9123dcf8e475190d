#pragma once
// Finds rigid models among a frame's unlabeled 3D points (SYSTEM.md §2.5): any number of models,
// each from >= 3 matching markers out of N, robust to ghosts and extra markers.
//
// For a model, every pair of its markers is compared with every pair of points whose distance
// matches within the tolerance; a third point matching both distances to a third marker gives
// a hypothesis, posed by a rigid fit. The pose predicts the other markers, which take the
// nearest unused point within the tolerance; the pose is refit over all matched markers. The
// hypothesis with the most matched markers wins, then the lowest residual (for a model with a
// tilt limit, residual and tilt each against its limit: the more upright of two equal fits); the
// search stops at the first hypothesis that matches every marker of a model of four or more
// (three-marker models weigh every candidate: any triangle of the right shape is a full match).
// Models are searched largest first and a point serves one model only.
//
// Tracking (identity between frames): a model found in a recent frame is first looked for where
// its pose predicts it (constant velocity); that hypothesis wins ties against the full search, so
// a near-symmetric model does not flip to its mirror pose, and when it matches every marker the
// full search is skipped. A tracked three-marker model with one marker hidden (and a model whose
// layout follows sliding clothing, with two seen) is posed from the two and the prediction
// (ModelMatch::num_matched == 2) for up to max_track_gap_frames. A skin model seen in the last
// frame keeps its markers' identities: a pose from the full search that gives a marker the point
// the track expects another of its markers at (a chest slid one vertebra down its spine markers)
// is not taken, and two markers where the track puts them pose the model instead. A loose marker
// seen in the last frame is also looked for where its point moved with the model's points (a
// deformed model's frame shifts with the markers it is fitted to; the points do not).
// Feed frames in time order; ResetTracking() between takes.
#include <optional>
#include <span>
#include <vector>

#include "irmocap/geometry/cloud_grid.h"
#include "irmocap/geometry/rigid_fit.h"
#include "irmocap/track/rigid_model.h"

namespace irmocap {

struct ModelRecognizerOptions {
  bool track = true;               // predict from the previous frames' poses
  double track_radius_mm = 50.0;   // a predicted marker takes the nearest point this close (then refit)
  double track_max_rotation_deg = 15.0;  // the tracked pose may turn this far from the prediction
  int max_track_gap_frames = 10;   // frames a model may go unseen and still be predicted
  int coast_frames = 3;            // report the predicted pose (ModelMatch::predicted) this many frames
  Vec3d up{0.0, 0.0, 1.0};         // the world's up: RigidModel::max_tilt_deg is measured against it
  void Check() const;              // throws std::invalid_argument
};

class ModelRecognizer {
 public:
  // Checks every model and the options (std::invalid_argument).
  explicit ModelRecognizer(std::vector<RigidModel> models, ModelRecognizerOptions options = {});

  // matches->at(m) for models()[m]; `points` in world mm (ghosts and free markers included).
  void Recognize(std::span<const Vec3d> points, std::vector<ModelMatch>* matches);

  const std::vector<RigidModel>& models() const { return models_; }
  const ModelRecognizerOptions& options() const { return options_; }
  // Forgets the previous poses (a new take, or frames out of order).
  void ResetTracking();
  // Forgets one model's track and its learned layout: the next frame looks for it afresh (a caller
  // found the tracked pose impossible, e.g. a torso lying on its side).
  void ForgetTrack(size_t model_index);
  // How often the prediction alone found a model (the full search was skipped), for statistics.
  uint64_t tracked_hits() const { return tracked_hits_; }
  // Model `model_index` belongs with model `anchor_index` (a pelvis with its actor's chest): when
  // the anchor is found earlier in the same frame (models are searched largest first), the full
  // search takes no pose of the model farther than `reach_mm` from the anchor's (origin to origin).
  // Another actor's pelvis 3 m away fitted an adult's pelvis model better than her own markers did.
  // Nor a pose turned more than `max_turn_deg` from the anchor's (both in body frames, H-Anim): a
  // three-marker pelvis with an ASIS hidden fitted an elbow, the sacrum and the other ASIS turned
  // front to back under its chest. 180: any turn.
  void SetReach(size_t model_index, size_t anchor_index, double reach_mm, double max_turn_deg = 180.0);
  // A point of model `model_index` (a limb cluster's joint) lies `distance_mm` +- `tolerance_mm`
  // from a point of model `anchor_index` (its parent joint: the hip centre in the pelvis, the knee
  // in the thigh's cluster) when the anchor is found earlier in the same frame. A plate of three
  // markers nearly isosceles fits its markers as well turned over, its joint then 300-600 mm off
  // (a runner's shank plate, Hamner 2010: its ankle never within 5 mm in 200 frames).
  void SetJointReach(size_t model_index, const Vec3d& point_in_model_mm, size_t anchor_index,
                     const Vec3d& point_in_anchor_mm, double distance_mm, double tolerance_mm);
  void ClearReach();  // every model searched anywhere again

 private:
  struct Hypothesis {
    Rigid3 world_from_model;
    double rms_mm = 0.0;
    int matched = 0;
    bool tracked = false;  // from the prediction: wins ties
    double loose_miss = 0.0;  // full search: how far its loose markers are from free points (LooseMiss)
    bool in_followed_layout = false;  // full search: posed in followed_layout_ (found at its distances)
  };
  static constexpr int kNeverSeen = 1 << 20;  // Track::loose_unseen_frames of a marker not seen yet
  struct Track {
    Rigid3 last, before;  // the two most recent poses
    bool has_last = false, has_before = false;
    int frames_since = 0;  // frames since `last`
    int two_marker_frames = 0;  // consecutive frames posed from two markers and the prediction
    // Where each loose marker was last seen, in the model frame (starts at the taught position):
    // a hidden loose marker stays where the skin last put it, not where it was at teaching time.
    std::vector<Vec3d> loose_local;
    std::vector<int> loose_unseen_frames;  // per marker: frames since its point was last taken
    // Every marker's point in the last frame it was published found (world mm), and whether the
    // marker had one: the points' own motion, free of how the model's frame was fitted.
    std::vector<Vec3d> last_point_mm;
    std::vector<uint8_t> had_point;
    // Where each rigid marker sat on the model when every one was last seen (the skin under a
    // torso model shifts over a take): the tracked pose is fitted to this layout, so hiding one
    // marker does not turn the model by that marker's share of the deformation.
    std::vector<Vec3d> seen_local;
    bool has_seen_local = false;
    // Per marker: frames since its seen_local place was last written (this frame: 0; kNeverSeen:
    // never). A followed layout writes the places of the markers it matched, the others keep theirs.
    std::vector<int> seen_local_frames_ago;
    bool layout_followed = false;  // seen_local has left the skin's drift (FollowLayout)
    bool kept_followed_layout = false;  // this track wrote followed_layout_ (ForgetTrack drops it)
    // A three-marker model: its markers in the model frame when all three were last matched, and
    // how many frames ago (kNeverSeen: not yet); the shape a pose from three points must keep.
    std::vector<Vec3d> shape_local;
    int shape_frames_ago = kNeverSeen;
  };
  void ResetTrack(size_t model_index);
  // Assigns to every model marker the nearest free point within `first_radius_mm` of where the
  // hypothesis puts it, refits, then again within the model's tolerance.
  // False when fewer than `min_matched` markers find a point (the hypothesis cannot win).
  // `layout`: the model's markers in its frame (default: as taught); `loose_layout`: where its
  // loose markers are (default: as taught). A point nearer a loose marker's place than a rigid
  // marker's is not that rigid marker (T2 beside C7).
  bool Evaluate(const RigidModel& model, std::span<const Vec3d> points, Hypothesis* hypothesis,
                double first_radius_mm, int min_matched, const std::vector<Vec3d>* layout = nullptr,
                std::span<const Vec3d> loose_layout = {});
  // The free point (not used_) nearest `place` within `radius_mm`, -1: none.
  int32_t NearestFreePoint(std::span<const Vec3d> points, const Vec3d& place, double radius_mm);
  // `pose` moved by the median offset (per axis) from its rigid markers' places (`layout`) to the
  // nearest free point within `radius_mm` of each: a prediction a marker's spacing off (after a frame
  // the model coasted through) puts some places nearer a neighbour's point, but most of them find
  // their own, all off by the same step. Unchanged with fewer than three rigid markers near.
  Rigid3 RecentredOnNearestPoints(const RigidModel& model, std::span<const Vec3d> points, const Rigid3& pose,
                                  const std::vector<Vec3d>& layout, double radius_mm);
  // Keeps `layout` (model frame, every rigid marker as seen) as the model's learned layout.
  void LearnLayout(size_t model_index, const std::vector<Vec3d>& layout);
  // A full-search pose's loose markers against the free points (0: each has one at its taught place,
  // 1: none within its slack), averaged: of two poses matching as many rigid markers, the one whose
  // loose markers are where it puts them is the model (a child's chest slid one vertebra down fits
  // its three seen rigid markers better than the true pose, its shoulders 30 mm off).
  double LooseMiss(const RigidModel& model, std::span<const Vec3d> points, const Rigid3& world_from_model,
                   std::span<const Vec3d> loose_layout = {});  // loose places in the model (default: taught)
  // The tracked pose (hypothesis in: the prediction) corrected to the two rigid markers that lie
  // nearest their predicted places at the model's distance; false when no such pair.
  bool TwoMarkerPose(const RigidModel& model, std::span<const Vec3d> points, const std::vector<Vec3d>& layout,
                     Hypothesis* hypothesis);
  // Gives each rigid marker still unmatched the one free point within twice the drift allowance
  // of where the layout puts it (none when two are there; a point nearer a loose marker's place
  // in `loose_layout` is not one); returns how many were given one.
  // A point where another model's track predicts one of its markers is not given.
  // `layout_frames_ago`: per marker, how old its place in the layout is (empty or kNeverSeen: taught,
  // not seen). A place seen k frames ago gives the marker no more than one tolerance per frame to
  // have slid from it.
  int AddDriftedMarkers(size_t model_index, std::span<const Vec3d> points, const std::vector<Vec3d>& layout,
                        std::span<const Vec3d> loose_layout, const Rigid3& world_from_model,
                        std::span<const int> layout_frames_ago = {});
  // The pose a track predicts for this frame: constant velocity from its last two poses when it
  // was seen in the previous frame (and not posed from two markers), else its last pose.
  static Rigid3 PredictedPose(const Track& track);
  // predicted_owner_: per point, the model whose track (seen in the last frame, or coasting) predicts one of
  // its rigid markers within the model's tolerance of it; kSeveralOwners when more than one.
  void MarkPredictedOwners(std::span<const Vec3d> points);
  // A tracked pose matching every rigid marker, refitted to the taught layout (which anchors the
  // model's frame); false for a rigid body (RigidModel::skin_drift_mm 0) and when the skin has
  // carried a marker beyond skin_drift_mm from its taught place. Updates the track's seen layout.
  bool AnchorToTaughtLayout(const RigidModel& model, std::span<const Vec3d> points, std::span<const int32_t> assignment,
                            Track* track, Hypothesis* h);
  // Markers on sliding clothing, beyond the skin's drift from the taught layout: the track's
  // seen layout moves to where a tracked pose that matched every rigid marker puts them.
  void FollowLayout(const RigidModel& model, std::span<const Vec3d> points, std::span<const int32_t> assignment,
                    const Rigid3& world_from_model, Track* track);
  // Fills `match` from a pose: found (with the matched points) or predicted (all theoretical);
  // places the loose markers and updates the track's loose layout.
  void Publish(const RigidModel& model, std::span<const Vec3d> points, const Rigid3& world_from_model,
               bool found, Track* track, ModelMatch* match);

  std::vector<RigidModel> models_;
  ModelRecognizerOptions options_;
  Vec3d up_{0.0, 0.0, 1.0};  // options_.up, normalized
  std::vector<Track> tracks_;
  uint64_t tracked_hits_ = 0;
  std::vector<std::vector<double>> model_distances_;  // per model, i * n + j
  // Per model: the layout its rigid markers last showed all together (AnchorToTaughtLayout), kept
  // through lost tracks until ResetTracking: a full search poses the model in it. A subject stands
  // otherwise than in the static (a child's chest 13 mm rms off its taught layout, in every frame):
  // fitted to the taught layout, the true pose of three seen markers loses to three wrong points
  // of the same shape. Only a layout farther than a quarter of the tolerance from the taught one.
  std::vector<std::vector<Vec3d>> learned_layout_;
  std::vector<uint8_t> has_learned_layout_;
  // Per model: the layout its rigid markers last showed all together while the track followed
  // clothing that slid beyond the tolerance (FollowLayout), and its distances (i * n + j). Kept
  // through a lost track: hockey pants slid 130 mm over a shot, and once the pelvis was lost for
  // 0.4 s (its markers hidden in runs), no triple of points lay at the taught distances for the rest
  // of the take. A full search also looks for triples at these distances, and takes a pose in this
  // layout only with every rigid marker matched.
  std::vector<std::vector<Vec3d>> followed_layout_;
  std::vector<std::vector<double>> followed_distances_;
  std::vector<uint8_t> has_followed_layout_;
  void KeepFollowedLayout(size_t model_index, const std::vector<Vec3d>& layout);
  // The clothing slides on while the model is lost (the pants 13-17 mm further in the 95 frames
  // the wrist shot's pelvis was lost): its distances are sought within this many tolerances.
  static constexpr double kFollowedLayoutSlack = 2.0;
  std::vector<size_t> search_order_;                  // largest model first
  struct Reach {
    int anchor = -1;  // none
    double reach_mm = 0.0;
    double max_turn_deg = 180.0;
  };
  std::vector<Reach> reach_;  // per model (SetReach)
  struct JointReach {
    int anchor = -1;  // none
    Vec3d point_in_model_mm{0.0}, point_in_anchor_mm{0.0};
    double distance_mm = 0.0, tolerance_mm = 0.0;
  };
  std::vector<JointReach> joint_reach_;  // per model (SetJointReach)
  std::vector<size_t> search_rank_;  // per model: its place in search_order_
  // Scratch, reused.
  std::vector<uint8_t> used_;  // per point: taken by a model this frame
  static constexpr int32_t kNoOwner = -1, kSeveralOwners = -2;
  std::vector<int32_t> predicted_owner_;  // per point: MarkPredictedOwners
  std::vector<uint32_t> taken_stamp_;  // per point: == stamp_ when taken in the current pass
  uint32_t stamp_ = 0;
  size_t rigid_count_ = 0;  // of the model being evaluated
  std::vector<int32_t> assignment_, best_assignment_;
  std::vector<Vec3d> fit_source_, fit_target_;
  // FitRigid of fit_source_ onto fit_target_, remembering the last inputs and answer: Evaluate's
  // second pass and AnchorToTaughtLayout often fit the very points the step before fitted (the
  // same answer, bit for bit, without the work).
  std::optional<RigidFit> FitSourceToTarget();
  std::vector<Vec3d> last_fit_source_, last_fit_target_;
  std::optional<RigidFit> last_fit_;
  bool has_last_fit_ = false;
  std::vector<Vec3d> loose_in_world_;  // Evaluate: the loose markers' places for the hypothesis
  // The frame's points, indexed (issue 20, item 5): every "nearest point within r" asks the grid,
  // and the full search walks each point's neighbours within max_model_reach_mm_ (the largest
  // distance between two markers of a model, plus its tolerance), not the whole cloud. Both give
  // the points in index order, as the scans they replace: the same hypotheses, the same winner
  // (a neighbour list is sorted by distance, so that the points at a marker pair's distance are
  // one range of it; that range is then taken in index order).
  static constexpr double kGridCellMm = 100.0;
  CloudGrid grid_;
  std::vector<int32_t> near_;  // scratch: a grid query's answer
  double max_model_reach_mm_ = 0.0;
  std::vector<uint32_t> neighbour_start_;  // per point + 1: its run in neighbour_/neighbour_mm_
  std::vector<int32_t> neighbour_;         // per point by distance (the point itself included)
  std::vector<double> neighbour_mm_;       // the distance to each, ascending per point
  std::vector<std::pair<double, int32_t>> run_;  // scratch: one point's neighbours, to sort
  std::vector<int32_t> b_candidates_, c_candidates_;  // scratch: at a marker's distance, ascending index
  CloudGrid reach_grid_;                   // cells of max_model_reach_mm_, for the neighbour lists
};

}  // namespace irmocap
