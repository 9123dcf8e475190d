#pragma once
// Epipolar correspondence across any number of cameras (>= 2), ghost candidates, and
// triangulation (SYSTEM.md §2.4).
//
// 1. Candidates: for every camera pair, every pair of 2D points within `epipolar_tolerance_px`
//    of each other's epipolar line is triangulated (all of them: n points on one line give n
//    candidates, n-1 of them ghosts). Each candidate is extended with the nearest 2D point in
//    every other camera that reprojects within `reprojection_tolerance_px`, then triangulated
//    from all its views. Candidates behind a camera, outside the depth range or the optional
//    capture volume are dropped, and so are duplicates (the same views found from several pairs).
//    With three or more cameras, a pair is triangulated at once only when some point of another
//    camera lies near both its points' epipolar lines there and near where its rays pass closest
//    (MayHaveAThirdView: a view that could join it); the others (most of them ghosts) wait until the
//    candidates made so far are resolved: a pair one of whose points a marker of >= 3 views takes
//    would be ruled out by it and is never made (AddFreeTwoViewCandidates; a two-view candidate
//    cannot change the fate of one with more views, so the outputs are those of making every pair,
//    as long as MayHaveAThirdView misses no view that would have joined: BENCHMARKS.md).
//    Of a candidate with >= 3 views, a view whose blob is much narrower than the others give it
//    at its depth (a limb cuts it) weighs little, and a split centre the other views disagree
//    with leaves (issue 15); with >= 4 views, so does a plain one (another marker's blob on
//    this marker's ray).
// 2. Resolution, "each 2D point is used once": candidates are taken best first (more views,
//    then lower error). One whose 2D points no other open candidate uses is confirmed; one
//    that shares a point with a confirmed candidate is ruled out. A candidate also wins over
//    its rivals when it has >= 3 views and they have fewer, or when every rival's error
//    exceeds its own by more than `ghost_margin_px`. This repeats until nothing changes.
//    One blob may be the image of two markers (one hidden behind the other in that camera): a
//    candidate of >= 4 views whose points a confirmed one took in some cameras keeps its other
//    views (two or more) instead of being ruled out.
//    A merged blob (two or more markers in one spot, not used for 3D) may hide the true partner
//    of a 2D point: a two-view candidate whose point's epipolar line crosses a merged blob in
//    the other camera is never confirmed (a marker seen in one camera only gives only ghosts).
//    Nor is a two-view candidate one of whose views is a plain blob much narrower than the other
//    at its depth (a sliver a limb leaves, centred on the sliver), nor one whose estimated centre
//    (a split, a cut disc) the other view disagrees with, nor one whose cut disc the detector
//    recentred, or a split marker, holds too little flux for a whole marker of its camera at its
//    depth (a sliver's), nor one whose recentred blob holds about two markers' flux, nor one of a
//    merged blob that may be one cut disc at its centroid (its centre's side unknown: kCentreUnknown),
//    nor one of three views with such a view and a sliver's among the others. (With the blob's narrow
//    axis, the other view's epipolar line places such a centre where it crosses the axis, and the
//    point is triangulated from there; it is confirmed only when the side is beyond doubt and nothing
//    else speaks against it: PlaceCentresOnTheirAxes.)
// 3. What is left open is reported as kAmbiguous, with one group id per set of rivals.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <span>
#include <vector>

#include "irmocap/camera/rig.h"
#include "irmocap/reconstruct/marker3d.h"
#include "irmocap/reconstruct/point_grid.h"
#include "irmocap/reconstruct/triangulate.h"

namespace irmocap {

// A view's blob narrower than this share of the width the marker's other views give it at its
// depth is cut by something in front (rendered walks: slivers a limb leaves are 0.4-0.6, whole and
// blurred blobs 0.8-1.25).
inline constexpr double kCutWidthRatio = 0.7;

// Of two views, an estimated centre (a cut disc the detector recentred, a split) whose blob is
// narrower than this share of the other view's at its depth is a sliver's: rendered 2-camera
// walks, recentred views of markers at least half visible 0.59-0.82 (5-95 %), of slivers (less
// than half) 0.49-0.78; below 0.6 lie 25 of the 29 recentred centres > 1 px off.
inline constexpr double kSliverOfAnEstimatedCentreRatio = 0.6;

// A split or recentred marker's centre farther than this from where a marker's other views put
// it (and beyond 3 sigma of its stated uncertainty) is not that marker's: a wrong split lies
// >= 1 px off every true centre, right ones 0.2-0.3 px RMS under occlusion and blur.
inline constexpr double kDisagreeingCentrePx = 0.75;

// Of a candidate with at least this many views, a plain view (no stated uncertainty) is another
// marker's when the other views agree best without it and it lies farther than kDisagreeingCentrePx
// (and 3 sigma of a cut view's uncertainty) from the point they give (DropAnotherMarkersView): three
// others tell which view is not this marker's; two cannot (either may be).
inline constexpr int kPlainViewJudgedFrom = 4;

// A camera of which DropAnotherMarkersView took at least this many views out of candidates in one
// frame, and at least a third of the views it judged, is off itself (moved), not seeing other
// markers' blobs: its views stay (CameraDrift names it from their residuals).
inline constexpr int kOffCameraDroppedViews = 3;

// Of two views, a cut disc the detector recentred (Marker2D::truncated, not split) whose blob holds less
// than this share of the flux a whole marker of its camera has at its depth is a sliver's, and its
// recentring guessed the side of the cut: rendered 2-camera walks (--occlusion-blur --reflections),
// against the frame's own reference (LearnFluxReferences), the 7 recentred centres 1.1-1.5 px off in
// confirmed two-view points 0.20-0.42, the 4241 right ones 0.44 / 0.49 / 0.59 at 0.5 / 1 / 5 %.
inline constexpr double kFaintRecentredFluxShare = 0.45;

// The mirror image: a recentred view (not split) holding more than this share of a whole marker's
// flux at its depth is two markers whose blobs ran together, taken for one cut disc (a cut disc holds
// at most one whole marker's flux, two touching markers about twice it): of two views it is not
// confirmed, and of more it leaves a point that lies farther than kDisagreeingCentrePx from it.
inline constexpr double kBrightRecentredFluxShare = 1.5;

// A view of unknown centre (kCentreUnknown) with its blob's narrow axis (Reconstruct's `cut_shift_px`)
// in a two-view candidate: the disc's centre lies on that axis through the centroid (rendered 2-camera
// walks: 0.03 px off it, median), 1-2.6 times the cut-disc model's shift to one side (10-90 %). The
// other view's epipolar line crosses the axis where the centre is (PlaceCentresOnTheirAxes). Where the
// axis runs nearly along the line (|cos| of the angle between the axis and the line's normal below
// this), the crossing says nothing about the side: the centroid as before (five rendered 2-camera walks,
// 445 such blobs of one marker whose other view is known: 138 below 0.1, 83 at 0.1-0.2 where the crossing
// is 0.85 px RMS off in depth; above 0.2 it is 0.1-0.3 px RMS off, the centroid 0.6).
inline constexpr double kMinAxisCrossing = 0.2;
// The crossing farther from the centroid than this many of the blob's half widths (BlobWidthPx) is no
// centre of this blob (rendered walks: the true centres lie within 1.1 half widths at 90 %).
inline constexpr double kMaxCentreOffsetWidths = 1.5;
// Such a placed centre may confirm its two-view point only when the side is beyond doubt: the axis
// crosses the line steeply (|cos| at least this; rendered walks, with the centroid beyond 3 sigma: 86
// of the 445 blobs, all on the right side, 0.05 px median error in depth, 4 above 0.25 px), the centroid lies beyond 3 sigma off the
// line (the other side's candidate clearly inconsistent), and the other view is a plain blob.
inline constexpr double kConfirmAxisCrossing = 0.4;
// And only when its blob holds less flux than a whole marker of its camera at its depth: a disc a chord
// cuts to below the detector's merged roundness (0.86) shows less than 0.9 of its area, while two
// touching markers hold more than one's flux (rendered walks, the placed centres of confirmed two-view
// points: 23 of 28 were ghosts 5-21 mm off, every one two markers' blob, 1.06-1.67 times the camera's
// median blob flux; the five right ones 0.44-0.62). No flux reference this frame: not confirmed.
inline constexpr double kMaxCutDiscFluxShare = 0.9;
// And only when the placed centre lies within this many of the cut-disc model's shifts of the centroid:
// a disc a chord cuts, of roundness 0.53-0.86 (the blobs flagged merged and given a shift), has its
// centroid 1.3-2.1 model shifts off its centre (the model's 0.6 x radius x (1 - roundness) is fitted to
// blurred discs); the ghosts above lay 4.2-5.3 shifts off, the right ones 1.1-2.0.
inline constexpr double kMaxConfirmedOffsetShifts = 3.0;

// A candidate of three or more views with a view of unknown centre (kCentreUnknown) is confirmed only with
// at least this many views of known centre besides: two known views and a merged blob agree on a point
// whether that blob is the marker's cut disc or two touching markers (rendered 4-camera walks,
// --occlusion-blur --reflections, with the blobs whose one predicted marker does not centre them
// flagged as maybe one cut disc too: with two, confirmed points with such a view > 1 px off every
// marker rose 0 -> 8 and 1 -> 4, confirmed ghosts 4 -> 6; with three, 0 -> 0 and 1 -> 1, the
// recall of every 4-camera row within -3 .. +9 markers). Such a point is reported (kAmbiguous).
inline constexpr int kMinKnownViewsBesideAnUnknownCentre = 3;

// The values of Reconstruct's `recentred` lists.
inline constexpr uint8_t kNotRecentred = 0;   // a whole blob's centroid, or a split marker
inline constexpr uint8_t kRecentred = 1;      // a cut disc the detector recentred on its whole disc
inline constexpr uint8_t kCentreUnknown = 2;  // a merged blob that may be one cut disc, at its centroid

// A whole marker's flux falls with its depth as depth^-k, k = 2 (kFluxDepthExponent) for a disc
// whose image shrinks with the square of the depth (rendered walks, fitted per frame: 1.3-2.9 at 5-95 %,
// median 1.99; the wrong ones' shares move by < 0.01 for k between 1.5 and 2.5): LearnFluxReferences and
// WholeMarkerFluxShare scale each flux by depth^2.
inline constexpr int kFluxDepthExponent = 2;

// A camera's whole-marker flux at a depth is learnt per frame from at least this many plain views
// (neither split nor recentred) of confirmed points; with fewer, no view is judged by its flux.
inline constexpr size_t kMinFluxReferences = 5;

// A third view within the reprojection tolerance of the point two views give lies near both views'
// epipolar lines in its camera, within that tolerance plus the two-view point's residuals as they look
// from there (they grow with the ratio of the depths); pairs with no point of any third camera within
// this factor x (epipolar + reprojection tolerance) of both lines are left to the end
// (MayHaveAThirdView).
inline constexpr double kThirdViewLineToleranceFactor = 2.0;

// The two-view point's distance from the middle of its rays' common perpendicular, seen from a third
// camera, against the pair's epipolar distance seen from its own: it grows with the ratio of the depths;
// measured on the ring and arc rigs at 2-8 cameras, at most 0.58 (BENCHMARKS.md). A third view is
// looked for within the reprojection tolerance plus this times the pair's tolerance (MayHaveAThirdView).
// (A marker whose first pair misses its third view this way is still found from its next pair, which
// sees the first pair's view: only a pair of two views is ever left out.)
inline constexpr double kThirdViewDepthRatio = 1.0;

// Rays closer to parallel than this (sine of their angle) meet nowhere in particular: the look at their
// closest point is skipped (MayHaveAThirdView).
inline constexpr double kThirdViewMinSinAngle = 0.05;

// Half width (px) of a blob across its narrow axis, from its area and roundness (an ellipse's
// minor semi-axis): a disc's radius; motion blur lengthens a blob but leaves this.
inline double BlobWidthPx(double area_px, double roundness) {
  return std::sqrt(std::max(0.0, area_px * roundness) / 3.14159265358979);
}

struct ReconstructorOptions {
  double epipolar_tolerance_px = 1.5;     // max distance of a 2D point from the epipolar line
  double reprojection_tolerance_px = 1.5; // max residual of a view added to a candidate
  double ghost_margin_px = 0.5;           // error lead that rules a rival out
  double min_depth_mm = 100.0;            // candidates closer to a camera are dropped
  double max_depth_mm = 30000.0;
  bool use_volume = false;                // drop candidates outside [volume_min, volume_max] (world, mm)
  Vec3d volume_min_mm{-1e9};
  Vec3d volume_max_mm{1e9};
  void Check() const;  // throws std::invalid_argument naming the field and its allowed range
};

struct ReconstructorStats {
  uint64_t frames = 0;
  uint64_t candidates = 0;   // before resolution (pairs AddFreeTwoViewCandidates left out are not made)
  uint64_t ruled_out = 0;    // ghosts geometry ruled out
  uint64_t confirmed = 0;
  uint64_t ambiguous = 0;
};

struct Reconstruction {
  std::vector<Marker3D> markers;
  std::vector<MarkerView> views;  // referenced by Marker3D::first_view / num_views
  void Clear() {
    markers.clear();
    views.clear();
  }
  std::span<const MarkerView> ViewsOf(const Marker3D& marker) const {
    return {views.data() + marker.first_view, marker.num_views};
  }
};

class Reconstructor {
 public:
  Reconstructor(Rig rig, ReconstructorOptions options = {});  // throws std::invalid_argument

  // points_px[c]: ideal (undistorted) pixel positions of the usable 2D markers of camera c.
  // `index_of[c]` (optional, same length) maps them back to the detector's list for MarkerView::index.
  // `merged_px[c]` (optional): merged blobs of camera c as (x, y, radius) in ideal pixels.
  // `uncertainty_px[c]` (optional, same lengths as points_px): each point's stated uncertainty
  // (Marker2D::uncertainty_px; a split marker's): its pairs' epipolar tolerance grows by three
  // of them, and triangulation weighs it less.
  // `width_px[c]` (optional, same lengths): each blob's half width across its narrow axis (px;
  // BlobWidthPx), which motion blur does not widen. A marker of >= 3 views whose blob in one
  // camera is much narrower than its depth predicts from the others is cut there (a limb hides
  // part of it, so its centroid lies on the visible part): that view keeps the marker's 2D point
  // but weighs little; of a two-view candidate, one view much narrower than the other is a
  // sliver's and the candidate is not confirmed (kAmbiguous) (issue 15).
  // `flux[c]` and `recentred[c]` (optional, together, same lengths): each blob's flux
  // (Marker2D::flux) and whether it is a cut disc the detector recentred (kRecentred: truncated, not
  // split), or a merged blob that may be one cut disc at its centroid, its centre's side unknown
  // (kCentreUnknown: Marker2D::MayBeOneCutDisc): such a view weighs little among three or more and
  // never confirms a point of two (reported kAmbiguous; it may be two touching markers, and of two
  // views its error along the epipolar line is depth); a candidate of three views that loses it to
  // another marker keeps its other two (KeepFreeViews).
  // A two-view candidate one of whose views is recentred or split (a stated uncertainty) and holds
  // less than kFaintRecentredFluxShare of the flux its camera's whole markers have at its depth is not
  // confirmed (kAmbiguous), and a confirmed point of >= 3 views loses such a view; the whole-marker
  // flux is learnt from this frame's own confirmed points (LearnFluxReferences), nothing carried between
  // frames.
  // `cut_shift_px[c]` (optional, same lengths): of a view of unknown centre, the cut-disc model's shift
  // along its blob's narrow axis (ideal pixels; Marker2D::cut_shift_px); its centre lies on that axis.
  // Of two views, the other view's epipolar line then places the centre where it crosses the axis
  // (PlaceCentresOnTheirAxes), and the point is triangulated from it; such a point is confirmed only
  // when the side is beyond doubt (kConfirmAxisCrossing), else reported kAmbiguous as before.
  void Reconstruct(std::span<const std::vector<Vec2d>> points_px, Reconstruction* out,
                   std::span<const std::vector<uint32_t>> index_of = {},
                   std::span<const std::vector<Vec3d>> merged_px = {},
                   std::span<const std::vector<double>> uncertainty_px = {},
                   std::span<const std::vector<double>> width_px = {},
                   std::span<const std::vector<double>> flux = {},
                   std::span<const std::vector<uint8_t>> recentred = {},
                   std::span<const std::vector<Vec2d>> cut_shift_px = {});

  const Rig& rig() const { return rig_; }
  const ReconstructorOptions& options() const { return options_; }
  const ReconstructorStats& stats() const { return stats_; }

 private:
  // The epipolar line F x (a x + b y + c = 0 in the other camera's ideal pixels) and the length of
  // its normal (MakePairCandidates' scratch).
  struct EpipolarLine {
    Vec3d line;
    double norm;
    static EpipolarLine Of(const Mat3d& f, const Vec2d& x);
  };
  struct Candidate {
    Vec3d point;
    double error_px;
    int num_views;
    uint32_t key_offset;  // into keys_: one entry per camera, -1 = no view
    int state;            // 0 open, 1 confirmed, 2 ruled out, 3 removed (duplicate/subset)
    bool doubtful;        // not confirmed on its own: of two views (a merged blob may hold the true partner of one
                          // of its points, ...), or of three with one view of unknown centre and a sliver
    int32_t dropped_camera = -1, dropped_key = -1;  // the plain view DropAnotherMarkersView took out
    bool centre_placed = false;  // of two views: the view of unknown centre placed on its axis, the side beyond
                                 // doubt (PlaceCentresOnTheirAxes); its centroid's doubts do not apply
    // Of two views, what the cameras it lacks show where its point is (HowOtherCamerasSeeIt): -1 not
    // yet looked at; else the count of those whose image holds a blob over the point (it may hide there
    // behind another marker) and of those whose image shows nothing there.
    int8_t hidden_in = -1, empty_in = -1;
    bool behind_its_taker = false;  // the two free views of three, a plain one taken (KeepFreeViews)
  };
  // The steps of Reconstruct, in order.
  void StartFrame(std::span<const std::vector<Vec2d>> points_px);
  // Two 2D points of two cameras that may make a candidate (MakePairCandidates).
  struct PointPair {
    uint32_t camera_a, point_a, camera_b, point_b;
  };
  void MakeNearMasks(std::span<const std::vector<Vec2d>> points_px);
  // The near masks' tolerance (px): the pairing's with two cameras; with more, wide enough that a pair
  // whose candidate a third view would join passes MayHaveAThirdView (kThirdViewLineToleranceFactor).
  double NearMaskTolerancePx() const {
    return rig_.size() > 2 ? kThirdViewLineToleranceFactor * (options_.epipolar_tolerance_px + options_.reprojection_tolerance_px)
                           : options_.epipolar_tolerance_px;
  }
  // Whether some point of a camera other than i and j lies near both the epipolar line of camera i's
  // point a and that of camera j's point b (their near masks share a bit).
  // Then, a third camera's point near both lines must lie near the projection of the middle of the
  // rays' common perpendicular (pair_tolerance_px: the pair's epipolar tolerance).
  bool MayHaveAThirdView(size_t i, size_t a, size_t j, size_t b, double pair_tolerance_px,
                         std::span<const std::vector<Vec2d>> points_px) const;
  void MakePairCandidates(std::span<const std::vector<Vec2d>> points_px);
  // Triangulates the pair, extends it into the other views and adds it (unless_duplicate: not when a
  // candidate with the same views is there).
  void AddPairCandidate(const PointPair& pair, std::span<const std::vector<Vec2d>> points_px, bool unless_duplicate);
  // The deferred pairs none of whose points a marker of >= 3 views takes become candidates.
  void AddFreeTwoViewCandidates(std::span<const std::vector<Vec2d>> points_px);
  bool ExtendIntoOtherViews(Candidate& candidate, size_t i, size_t j, std::span<const std::vector<Vec2d>> points_px);
  void RemoveDuplicates();
  // Of each two-view candidate with one view of unknown centre whose narrow axis is known and the other
  // of known centre: the centre where the other view's epipolar line crosses that axis, and the point
  // triangulated from it (its error stays the centroid's: the ranking as before).
  void PlaceCentresOnTheirAxes(std::span<const std::vector<Vec2d>> points_px);
  // A candidate holding the view another one's DropAnotherMarkersView took out, and two or more of
  // that one's other views, is the same marker with the view that is not its: removed.
  void RemoveWithTheDroppedView();
  // A camera off in many candidates of the frame (kOffCameraDroppedViews) gets its views back.
  void KeepTheViewsOfAnOffCamera(std::span<const std::vector<Vec2d>> points_px);
  // The doubts of two-view candidates (MarkDoubtful, HasASliverView, an estimated centre the other
  // view disagrees with), for the candidates from index `first` on.
  void MarkTwoViewDoubts(size_t first, std::span<const std::vector<Vec2d>> points_px,
                         std::span<const std::vector<Vec3d>> merged_px);
  void MarkDoubtful(size_t first, std::span<const std::vector<Vec2d>> points_px,
                    std::span<const std::vector<Vec3d>> merged_px);
  void ResolveBestFirst(std::span<const std::vector<Vec2d>> points_px);
  // Of a candidate `x` one of whose points a confirmed one took: whether it keeps its other views
  // (a blob that is the image of two markers, one hidden behind the other); false: ruled out.
  bool KeepFreeViews(uint32_t x, std::span<const std::vector<Vec2d>> points_px);
  // Of a two-view candidate: looks at its point in every camera it lacks that sees that place (in
  // front of it, in its image) and counts those with a blob over it, within the blob's half width and
  // the reprojection tolerance (hidden_in), and those with none (empty_in). Cached in the candidate.
  void HowOtherCamerasSeeIt(Candidate& candidate, std::span<const std::vector<Vec2d>> points_px);
  // Of a two-view candidate: no camera it lacks shows a blob over its point, and one of them sees
  // that place (what a ghost's point looks like there).
  bool SeenNowhereElse(Candidate& candidate, std::span<const std::vector<Vec2d>> points_px) {
    HowOtherCamerasSeeIt(candidate, points_px);
    return candidate.hidden_in == 0 && candidate.empty_in > 0;
  }
  void GroupAmbiguous();
  void WriteOutput(std::span<const std::vector<Vec2d>> points_px, std::span<const std::vector<uint32_t>> index_of,
                   Reconstruction* out);

  bool TriangulateCandidate(Candidate& candidate, std::span<const std::vector<Vec2d>> points_px);
  int32_t Key(const Candidate& candidate, size_t camera) const { return keys_[candidate.key_offset + camera]; }
  double UncertaintyOf(size_t camera, int32_t point) const {
    return uncertainty_px_.empty() ? 0.0 : uncertainty_px_[camera][static_cast<size_t>(point)];
  }
  const RayTerms* RayOf(size_t camera, int32_t point) const {
    return &ray_terms_[point_offset_[camera] + static_cast<uint32_t>(point)];
  }
  bool InsideLimits(const Vec3d& point) const;
  // Of a candidate with >= 3 views, the one view with a stated uncertainty that the others
  // disagree with (its residual at the point they give beyond 3 sigma and kDisagreeingCentrePx) leaves.
  void DropADisagreeingCentre(Candidate& candidate, std::span<const std::vector<Vec2d>> points_px);
  // Of a candidate with >= kPlainViewJudgedFrom views, the plain view without which the others agree
  // best leaves when it lies beyond kDisagreeingCentrePx from the point they give.
  void DropAnotherMarkersView(Candidate& candidate, std::span<const std::vector<Vec2d>> points_px);
  // Of a two-view candidate: whether one view is a plain blob much narrower than the other at the
  // candidate's depth (a sliver a limb leaves; its centroid is not the marker's centre).
  bool HasASliverView(const Candidate& candidate) const;
  // Extra uncertainty (px) of each view of the candidate whose blob is cut (into cut_uncertainty_),
  // from the views' widths at `point`'s depths; false when no view is cut.
  bool FindCutViews(const Candidate& candidate, const Vec3d& point);
  // After a first resolution: marks doubtful every two-view candidate with a recentred view too
  // faint for a whole marker (kFaintRecentredFluxShare) or too bright for one (kBrightRecentredFluxShare);
  // true when one of them was confirmed (the resolution must run again).
  bool MarkRecentredViewsNotOneMarker();
  // After the resolution: a confirmed candidate with >= 3 views loses a recentred view too faint for
  // one whole marker, or too bright for one and farther than kDisagreeingCentrePx from the point (it
  // is triangulated again from the others).
  void DropRecentredViewsNotOneMarker(std::span<const std::vector<Vec2d>> points_px);
  // After the resolution: a confirmed candidate with >= 3 views loses a plain view (not recentred,
  // no stated uncertainty) too faint for one whole marker (kFaintRecentredFluxShare): a sliver's
  // centroid. `references_learnt`: LearnFluxReferences already ran in this frame.
  void DropFaintPlainViews(std::span<const std::vector<Vec2d>> points_px, bool references_learnt);
  // Whether a recentred view's flux share (WholeMarkerFluxShare) is no one whole marker's; a split
  // view (`recentred` false) is judged only as too faint. False for NaN (no reference).
  static bool NotOneMarkersFlux(double share, bool recentred) {
    return share < kFaintRecentredFluxShare || (recentred && share > kBrightRecentredFluxShare);
  }
  // Into flux_reference_, per camera: flux x depth^2 (mm^2) of a whole marker, the median over the
  // plain views of this frame's confirmed candidates; NaN with fewer than kMinFluxReferences.
  void LearnFluxReferences();
  // The share of a whole marker's flux (flux_reference_) that `point` of `camera` holds at `at`'s
  // depth; NaN when the camera has no reference this frame.
  double WholeMarkerFluxShare(size_t camera, int32_t point, const Vec3d& at);
  bool IsRecentred(size_t camera, int32_t point) const {  // (kRecentred or kCentreUnknown)
    return !recentred_.empty() && recentred_[camera][static_cast<size_t>(point)] != kNotRecentred;
  }
  bool IsCentreUnknown(size_t camera, int32_t point) const {
    return !recentred_.empty() && recentred_[camera][static_cast<size_t>(point)] == kCentreUnknown;
  }
  bool HasACentreUnknownView(const Candidate& candidate) const;
  double ViewUncertainty(size_t camera, int32_t point) const {
    return std::hypot(UncertaintyOf(camera, point), cut_uncertainty_[camera]);
  }

  Rig rig_;
  ReconstructorOptions options_;
  ReconstructorStats stats_;
  std::vector<Mat3d> fundamental_;  // [i * n + j]: x_j^T F x_i = 0 in ideal pixels
  // Scratch, reused every frame.
  std::vector<Candidate> candidates_;
  std::vector<int32_t> keys_;
  std::vector<Observation> observations_;
  std::vector<uint32_t> order_;
  struct SortKey {
    int num_views;
    uint32_t index;
    double error_px;
  };
  std::vector<SortKey> sort_keys_;  // ResolveBestFirst's scratch
  std::vector<std::vector<uint32_t>> users_;  // per camera point offset: candidates using it
  std::vector<uint32_t> point_offset_;        // first users_ slot of each camera
  std::vector<int32_t> group_of_;
  std::vector<RayTerms> ray_terms_;  // per camera point offset: its ray's share of the linear triangulation
  std::vector<PointGrid> grids_;  // per camera, for the extension into other views
  std::span<const std::vector<double>> uncertainty_px_;  // of the frame being reconstructed
  std::span<const std::vector<double>> width_px_;        // of the frame being reconstructed
  std::span<const std::vector<double>> flux_;            // of the frame being reconstructed
  std::span<const std::vector<uint8_t>> recentred_;      // of the frame being reconstructed
  std::span<const std::vector<Vec2d>> cut_shift_px_;     // of the frame being reconstructed
  std::vector<double> flux_reference_;  // per camera, this frame's (LearnFluxReferences; NaN: none)
  std::vector<std::vector<double>> flux_scratch_;  // per camera, LearnFluxReferences' values
  std::vector<double> cut_uncertainty_;  // per camera, of the candidate TriangulateCandidate last solved
  std::vector<double> cut_of_candidate_;  // DropAnotherMarkersView's copy of it
  std::vector<uint8_t> taken_;          // KeepFreeViews: per camera, the view a confirmed candidate took
  std::vector<int32_t> saved_keys_;     // KeepFreeViews: the candidate's keys before
  std::vector<int> judged_views_, dropped_views_;  // per camera, this frame's DropAnotherMarkersView
  std::vector<uint8_t> off_camera_;     // KeepTheViewsOfAnOffCamera: per camera
  std::vector<double> scaled_width_;     // scratch: per view, width x depth / fx
  // Scratch of MakeNearMasks and MakePairCandidates: [i * n + j] camera i's points' epipolar lines in
  // camera j, and their near masks (row a: mask_words_[j] words, bit b: camera j's point b near a's line).
  std::vector<std::vector<EpipolarLine>> lines_;
  std::vector<std::vector<uint64_t>> near_masks_;
  std::vector<std::vector<uint64_t>> pairing_masks_;  // [i * n + j], i < j: the same with the pairing's tolerance
  std::vector<size_t> mask_words_;  // per camera: 64-bit words of a mask over its points
  std::vector<PointPair> deferred_;  // pairs MayHaveAThirdView left for AddFreeTwoViewCandidates
  std::vector<PointPair> skipped_;   // deferred pairs a marker of >= 3 views took a point of
  std::vector<uint8_t> taken_by_marker_;  // per point offset: a confirmed candidate of >= 3 views holds it
  std::vector<Candidate> saved_candidates_;  // AddFreeTwoViewCandidates: before its trial resolution
  std::vector<int32_t> saved_all_keys_;
  std::vector<double> near_x_, near_y_, near_norm_, near_uncertainty_;  // camera j's points, side by side
  std::vector<double> near_limit_, wide_limit_;  // their first test's limits when no point has an uncertainty
};

}  // namespace irmocap
