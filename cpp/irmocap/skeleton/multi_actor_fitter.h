#pragma once
// MultiActorFitter: several actors in one volume, each with its own models, MocapConfig and
// history (one SkeletonFitter per actor). Every frame the actors are fitted one after another;
// the points an actor took (its models' markers, its joints' markers, a wrist band's second
// marker) are not offered to the actors after it, so a marker belongs to one actor at most.
//
// Order: the actors fitted in the last frame first, most model markers matched first (a tracked
// actor keeps its markers before one that is searching afresh could take them for its own);
// ties and actors not fitted keep their declared order. Deterministic.
//
// Continuity across actors: a point whose nearest last-frame marker (within kReserveRadiusMm: the
// points taken, and where the fits put hidden limb and model markers) was another actor's is
// offered to that actor only. Where two actors' knees
// pass each other, the actor fitted first would otherwise take the other's knee while its own is
// hidden, and both would keep the swapped markers from then on.
//
// Per-actor prediction (issue 20, item 5): an actor fitted in the last frame, every one of its
// models posed, is offered only the points near its last-frame markers (taken, or hidden where its
// fit put them: every point within kNearBodyMm of one, some up to about three times as far), so that its recognition and limb search cost what its own
// body's points do, not the whole cloud's. A limb with a joint neither seen nor predicted in the
// last frame widens this by a ball of the limb's reach around its shoulder or hip. Any other actor
// (new, lost, a model unposed) is offered every point, as before.
//
// Not thread-safe; one per stream. No allocation per frame after warm-up.
#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "irmocap/geometry/cloud_grid.h"
#include "irmocap/skeleton/mocap_config.h"
#include "irmocap/skeleton/skeleton_fitter.h"
#include "irmocap/track/model_recognizer.h"
#include "irmocap/track/rigid_model.h"

namespace irmocap {

struct ActorSpec {
  std::string name;
  std::vector<RigidModel> models;
  MocapConfig config;
};

class MultiActorFitter {
 public:
  // Throws std::invalid_argument: no actor, an empty or repeated name, or an actor whose config
  // or models its SkeletonFitter refuses (the message names the actor).
  explicit MultiActorFitter(std::vector<ActorSpec> actors, ModelRecognizerOptions recognizer = {});

  // Fits every actor to `points` (world mm). Results by actor index (declared order), with point
  // indices into `points`. Use consecutive frame indices: after a gap (or out of order) the last
  // frame's markers reserve nothing.
  void Fit(std::span<const Vec3d> points, uint64_t frame_index);

  size_t size() const { return fitters_.size(); }
  const std::string& name(size_t actor) const { return names_[actor]; }
  // The index of the actor called `name`, or -1.
  int ActorIndex(const std::string& name) const;
  const SkeletonFit& fit(size_t actor) const { return fits_[actor]; }
  // The actor's models found in the last frame (in the order of its models), indices into the points.
  const std::vector<ModelMatch>& matches(size_t actor) const { return matches_[actor]; }
  const SkeletonFitter& fitter(size_t actor) const { return fitters_[actor]; }
  // The order the actors were fitted in the last frame.
  std::span<const size_t> order() const { return order_; }
  // Per point of the last frame: the actor that took it, or -1.
  std::span<const int32_t> owner_of_point() const { return owner_; }
  // Models of different actors that recognition could confuse (CheckDistinct across actors),
  // in words; tracking keeps such actors apart once found, so these are warnings.
  const std::vector<std::string>& problems() const { return problems_; }
  uint64_t last_frame_index() const { return last_frame_; }
  // Forgets every actor's history (a new take).
  void Reset();
  // The per-actor prediction (on by default); off, every actor is offered every point not taken.
  void set_predict_bodies(bool on) { predict_bodies_ = on; }
  bool predict_bodies() const { return predict_bodies_; }
  // How many points each actor was offered in the last frame (by actor index).
  std::span<const size_t> offered_counts() const { return offered_counts_; }

 private:
  // A frame's marker motion at 100 frames/s (a foot in swing: up to 5 m/s).
  static constexpr double kReserveRadiusMm = 50.0;
  // A marker's motion over one frame and then some (a foot in swing at 5 m/s moves 170 mm at 30
  // frames/s): a point farther than this from all of an actor's last markers is not one of them.
  static constexpr double kNearBodyMm = 250.0;
  void ChooseOrder();
  // Also marks near_body_ and whole_cloud_ (the per-actor prediction).
  void Reserve(std::span<const Vec3d> points);
  void PredictBodies(bool consecutive);
  void RememberTaken(std::span<const Vec3d> points);
  void Take(size_t actor, int32_t point);

  std::vector<std::string> names_;
  std::vector<SkeletonFitter> fitters_;
  std::vector<std::string> problems_;
  uint64_t last_frame_ = 0;
  // Results in the caller's numbering.
  std::vector<SkeletonFit> fits_;
  std::vector<std::vector<ModelMatch>> matches_;
  // Scratch, reused every frame.
  std::vector<size_t> order_;
  std::vector<int> rank_;          // per actor: its priority this frame (higher first)
  std::vector<int32_t> owner_;     // per point
  std::vector<int32_t> reserved_;  // per point: the actor whose last-frame point is nearest, or -1
  // Where each actor's markers are expected this frame: the last frame's, taken and hidden ones as
  // fitted, moved on by their last step where the frame before had the same marker (two ankles
  // passing 17 mm apart in opposite directions were each nearer the other's last place).
  std::vector<Vec3d> last_taken_;
  std::vector<int32_t> last_taken_owner_;
  // Per actor, per identity (the 20 joints, then every model's markers in order): the marker's
  // place in the last frame and in the one before, and whether it had one.
  struct MarkerHistory {
    std::vector<Vec3d> last, before;
    std::vector<uint8_t> has_last, has_before;
  };
  std::vector<MarkerHistory> history_;
  std::vector<uint8_t> covered_;  // RememberTaken's scratch: per point, remembered by identity
  CloudGrid last_taken_grid_;      // over last_taken_: Reserve asks it, not every marker
  bool predict_bodies_ = true;
  std::vector<size_t> offered_counts_;
  std::vector<uint8_t> whole_cloud_;  // per actor: offered every point this frame
  std::vector<uint8_t> near_body_;    // per point x actor: near its last markers (or in a reach)
  // Cells of kNearBodyMm, hashed into kBodyCells buckets x actors: set where a cell lies next to
  // (or is) one holding one of the actor's last markers. A point in a set cell is near that body
  // (at least every point within kNearBodyMm of its markers; a bucket shared by two cells only
  // offers a few more points).
  static constexpr size_t kBodyCells = 4096;
  std::vector<uint8_t> body_cells_;
  struct Reach {
    Vec3d centre_mm;
    double radius2_mm2;
    size_t actor;
  };
  std::vector<Reach> reaches_;        // limbs not followed in the last frame: where they can be
  std::vector<Vec3d> offered_;     // the points not yet taken
  std::vector<int32_t> point_of_offered_;  // offered_[i] is points[point_of_offered_[i]]
};

}  // namespace irmocap
