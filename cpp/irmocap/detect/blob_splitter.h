#pragma once
// Takes a blob of touching markers apart (issue 15): how many markers it holds, and each one's
// sub-pixel centre.
//
// A marker's image is a disc, symmetric about its centre. Where two discs touch, the pixels
// on one marker's side of the line between them are that marker's alone; the far side is lost
// to the neighbour. Mirrored about the centre, that line bounds a slab of the marker's own
// pixels that is symmetric about the true centre, so the intensity-weighted centroid of the
// slab *is* the centre: the windowed centroid. The centres and the slabs are found together
// by iterating from the blob's moments; pixels that a slab's edge cuts count with the fraction
// inside. Each marker's radius follows from its slab's area (the area of a disc cut by a slab).
//
// The count is chosen by how well K discs explain the blob's pixels: one, two or more discs
// are fitted, and the explanation whose union best matches the blob's foreground (pixels in no
// disc, and disc area that is background), each further disc paying a toll, wins if within
// `max_mismatch`. A blob that no union of discs explains (a streak, a reflection) is not split:
// it stays a merged blob, which is never used for 3D.
//
// Two cut discs: a blob the image's edge cuts is one disc whose window is mirrored about the
// edge (the edge is a line like a neighbour's); a large blob that looks like one marker partly
// behind a limb (convex, bright up to a straight side) is never split without evidence of
// several markers (two brightness peaks, or a waist), and with `crescents` it is centred by a
// circle fitted to the arc the limb leaves.
//
// What the previous frames say (SplitHints::predicted_px, MarkerPredictor): one marker predicted
// where the blob's centroid is, and no sign of a second, makes the blob that one marker (its
// shape cut by a limb or spread by a halo; a crescent when large); several start the discs.
#include <cstdint>
#include <vector>

#include "irmocap/camera/image_mask.h"
#include "irmocap/geometry/types.h"
#include "irmocap/source/frame.h"

namespace irmocap {

struct BlobSplitterOptions {
  int max_markers = 3;              // at most this many markers per blob (2..6)
  double max_mismatch = 0.35;       // (pixels in no disc + disc area outside the blob) / blob area
  double min_separation = 0.6;      // centres closer than this many radii are one marker
  // A blob may be one marker partly behind a limb (a disc cut by a line). Off by default: by
  // shape alone a convex blob of two heavily overlapping markers looks the same (rendered pairs
  // 1.2-1.5 radii apart: 7-14 of 120 taken for one marker); the prediction will tell them apart.
  bool crescents = false;
  void Check() const;               // throws std::invalid_argument naming the field and its range
};

// One marker of a split blob.
struct SplitMarker {
  Vec2d pixel{0.0};            // centre, distorted image pixels
  double radius_px = 0.0;      // radius of its foreground disc (at the threshold)
  double flux = 0.0;           // weight of its own pixels (grey - threshold + 1)
  double uncertainty_px = 0.0; // 1-sigma estimate of the centre's error
};

// A blob's bounding box, inclusive.
struct PixelBox {
  int x0 = 0, y0 = 0, x1 = -1, y1 = -1;
};

// A straight line that ends what a camera sees of a blob (a masked rectangle's side): image
// points p with nx p.x + ny p.y <= c lie on the blob's side.
struct PixelWall {
  double nx = 0.0, ny = 0.0, c = 0.0;
};

// What the detector knows about a blob beyond its pixels.
struct SplitHints {
  const MaskedRows* mask = nullptr;              // masked pixels are not the blob's
  const std::vector<PixelWall>* walls = nullptr; // the sides of the masked rectangles it touches
  // Where the previous frames put markers inside the blob (image pixels; MarkerPredictor). One:
  // the blob is one marker (partly hidden, blooming) unless its peaks say otherwise; two or
  // more: the discs start there.
  const std::vector<Vec2d>* predicted_px = nullptr;
};

class BlobSplitter {
 public:
  explicit BlobSplitter(BlobSplitterOptions options = {});

  // The markers of the 8-connected blob of `area_px` pixels that holds pixel (seed_x, seed_y)
  // and lies in `box` (pixels >= threshold). Returns false (and leaves *markers empty) when
  // the blob is best explained by one disc or by no union of discs at all; except that a blob
  // cut by the image's edge may give one marker, centred on its visible part's mirror window.
  // `hints.walls` (the sides of the masked rectangles it touches) cut it as the image's edges do;
  // with one predicted marker inside, one marker is an answer too.
  bool Split(const ImageView& image, int threshold, const PixelBox& box, int seed_x, int seed_y, int area_px,
             std::vector<SplitMarker>* markers, const SplitHints& hints = {});

  const BlobSplitterOptions& options() const { return options_; }
  void set_options(const BlobSplitterOptions& options);
  // Makes room for blobs of up to `max_area_px` pixels, so that Split never allocates; larger
  // blobs, and blobs whose box exceeds 4 times that, are not split.
  void Reserve(double max_area_px);

 private:
  struct Edge {  // an image edge or wall the blob touches: grid points p with nx px + ny py <= c are inside
    double nx, ny, c;
  };
  struct Disc {
    double x, y, r;
    double flux = 0.0, area = 0.0, slab_half_width = 0.0;
  };
  void CollectPixels(const ImageView& image, int threshold, const PixelBox& box, int seed_x, int seed_y, int area_px,
                     const MaskedRows* mask, const std::vector<PixelWall>* walls);
  // Starts for the discs at the blob's distinct brightness peaks (a peak counts when the dip
  // on the way to every brighter one is deep against its own height); fewer than 2: none.
  void PeakStarts(std::vector<Disc>* discs);
  // Fits `trial_` and keeps it in `best_` when it explains the blob clearly better; false if
  // the fit failed (a disc lost its pixels, or two discs became one).
  bool TryFit(double* best_mismatch);
  // The pixel farthest outside every disc of `trial_`, if one lies more than a pixel outside;
  // num_pixels_ if none does.
  size_t WorstExplainedPixel() const;
  // Keeps `trial_` in `best_` when it explains the blob better (after the tolls).
  void Consider(double* best_mismatch, bool cut_by_a_wall);
  // The blob as the one marker predicted at `predicted` (grid coordinates), into best_: its
  // centroid if that lies at the prediction, else a disc behind a limb centred there; false
  // (best_ empty) when neither is.
  bool TakeThePredictedMarker(const Vec2d& predicted, double* best_mismatch);
  // best_ as split markers (image coordinates, with their uncertainties); true.
  bool WriteMarkers(const PixelBox& box, double best_mismatch, std::vector<SplitMarker>* markers) const;
  // Whether the blob looks like one disc cut by a straight occluding line (a marker partly
  // behind a limb); with `consider`, that explanation competes for best_.
  bool TryCrescent(double* best_mismatch, bool consider);
  // Whether the blob narrows and widens again along its long axis (touching markers do).
  bool HasAWaist(double cx, double cy, double major_angle) const;
  // The blob's weighted centroid and second moments, computed on first use in a Split: a blob
  // whose brightness peaks start a fit that explains it needs none of them.
  struct Moments;
  const Moments& BlobMoments() const;
  bool BlobHasAWaist() const;  // HasAWaist at the blob's moments, computed once per Split
  // Windowed centroids of `discs` (iterated in place); false if a disc lost its pixels.
  bool FitDiscs(std::vector<Disc>& discs) const;
  // FitDiscs' sums for two discs and no image edge (the common case), in one pass.
  void WindowSumsOfAPair(float nx, float ny, float offset, float cut_a, float cut_b, double* sum_w, double* sum_x,
                         double* sum_y, double* sum_a) const;
  double Mismatch(const std::vector<Disc>& discs) const;

  BlobSplitterOptions options_;
  PixelBox box_;
  size_t max_pixels_ = 1024;
  // The blob's pixels in grid coordinates (x, y), weight (grey - threshold + 1) and count (1;
  // 0 for the padding to a multiple of 4).
  std::vector<float> px_, py_, pw_, pc_;  // sized for the largest box (Reserve)
  size_t num_pixels_ = 0;
  size_t padded_pixels_ = 0;        // num_pixels_ rounded up to a multiple of 4
  double centroid_sums_[3] = {0, 0, 0};  // sum of weight, weight x, weight y (CollectPixels)
  float brightest_weight_ = 0.0f;   // the largest of the pixels' weights (CollectPixels)
  struct Moments {
    double cx = 0, cy = 0;          // weighted centroid, grid coordinates
    double major = 0, minor = 0;    // second moments along the principal axes (px^2)
    double major_angle = 0;         // direction of the major axis (radians)
  };
  mutable Moments moments_;         // valid when moments_ready_ (BlobMoments)
  mutable bool moments_ready_ = false;
  // The box grown by a border of one pixel, rows padded to a multiple of 4: each pixel's weight
  // (0 where the blob is not), and 1 / 0 as float for the mismatch.
  std::vector<uint8_t> grid_;
  std::vector<float> foreground_;
  std::vector<float> in_image_;     // 1 for grid cells inside the image, 0 beyond its edge
  std::vector<Edge> edges_;
  std::vector<float> evidence_;     // scratch: in_image_ with an occluding line's far side cleared
  double best_score_ = 0.0;         // of best_: mismatch plus the tolls for its discs and wall
  bool best_cut_by_a_wall_ = false; // best_ is one disc behind an occluding line
  bool peaks_distinct_ = false;     // PeakStarts found two or more distinct brightness peaks
  mutable int waist_ = -1;          // BlobHasAWaist's answer for this Split (-1: not asked yet)
  int grid_width_ = 0, grid_height_ = 0;
  size_t grid_cells_ = 0;           // grid_width_ * grid_height_ (grid_ has a few zero cells more)
  bool raster_order_ = true;        // the pixel lists hold the grid's foreground cells in raster order
  std::vector<int32_t> stack_;      // flood fill
  std::vector<Disc> best_, trial_;
  std::vector<int32_t> peaks_;      // box indices of local maxima
};

}  // namespace irmocap
