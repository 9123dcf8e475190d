#pragma once
// Finds bright markers in an 8-bit grey image in one pass: runs of pixels at or above the
// threshold are joined into 8-connected components (union-find on runs), while each run adds
// its weighted moments; the centroid weights each pixel by (grey - threshold + 1), which
// makes it continuous at the blob edge and keeps the sub-pixel error small.
// No allocation per frame once the internal buffers have grown to the scene's size.
#include <algorithm>
#include <cstdint>
#include <vector>

#include "irmocap/camera/camera_model.h"
#include "irmocap/camera/image_mask.h"
#include "irmocap/detect/blob_splitter.h"
#include "irmocap/detect/marker2d.h"
#include "irmocap/source/frame.h"

namespace irmocap {

struct BlobDetectorOptions {
  int threshold = 20;           // grey level: pixels >= threshold are foreground (1-255)
  double min_area_px = 2.0;     // smaller blobs are noise
  double max_area_px = 5000.0;  // larger blobs are lamps, reflections, not markers
  double min_roundness = 0.1;   // below: a streak or an edge, rejected (two touching markers: ~0.3)
  double merged_roundness = 0.86; // below (and >= min_roundness): flagged as merged markers (single blobs: >= 0.92)
  double min_merged_area_px = 6.0; // shape of smaller blobs is too noisy to judge
  size_t max_blobs = 4096;      // a frame with more blobs is clipped (Stats().clipped_frames)
  bool split_merged = true;     // take merged blobs apart into their markers (BlobSplitter)
  int max_markers_per_blob = 3; // at most this many markers in one merged blob (2..6)
  bool crescents = false;       // a merged blob may be one marker partly behind a limb (BlobSplitterOptions::crescents)
  void Check() const;           // throws std::invalid_argument naming the field and its allowed range
};

struct BlobDetectorStats {
  uint64_t frames = 0;
  uint64_t rejected_area = 0;
  uint64_t rejected_shape = 0;
  uint64_t merged = 0;          // blobs flagged merged (before splitting)
  uint64_t split_blobs = 0;     // of those, taken apart
  uint64_t split_markers = 0;   // markers they gave
  uint64_t slivers = 0;         // parts of split blobs too faint to be a marker's disc (no position)
  uint64_t truncated = 0;       // single blobs cut by the image edge, the mask or a limb, centred on their visible part
  uint64_t uncentred = 0;       // merged blobs that may be one cut disc at their centroid (Marker2D::MayBeOneCutDisc)
  uint64_t beside_mask = 0;     // blobs that touch the mask (their masked pixels are not theirs)
  uint64_t clipped_frames = 0;
};

class BlobDetector {
 public:
  explicit BlobDetector(BlobDetectorOptions options = {});  // throws std::invalid_argument on bad options

  // Replaces *markers with the blobs of `image`. With `camera`, also fills Marker2D::undistorted.
  // `predicted_px` (optional): where the previous frames put markers in this image
  // (MarkerPredictor::PredictInImage); a merged blob with one inside is one marker, with
  // several it is split from them (BlobSplitter, SplitHints); a small one with one inside is
  // that marker cut by a limb, centred on its whole disc on the prediction's side.
  void Detect(const ImageView& image, const CameraModel* camera, std::vector<Marker2D>* markers,
              const std::vector<Vec2d>* predicted_px = nullptr);

  const BlobDetectorOptions& options() const { return options_; }
  void set_options(const BlobDetectorOptions& options);
  const BlobDetectorStats& stats() const { return stats_; }
  // Pixels to ignore (static reflections; Camera::mask): background to the scan, and a wall
  // the blobs beside them are centred against. Checked against each image's size in Detect.
  void set_mask(ImageMask mask);
  const ImageMask& mask() const { return mask_; }

 private:
  struct Run {
    int x0, x1;  // [x0, x1)
    int label;
  };
  struct Moments {
    double w = 0, wx = 0, wy = 0, wxx = 0, wyy = 0, wxy = 0;
    int area = 0;
    uint8_t peak = 0;
    PixelBox box;               // bounding box (inclusive)
    int seed_x = 0, seed_y = 0; // one pixel of the blob
    void Add(const Moments& m) {
      w += m.w;
      wx += m.wx;
      wy += m.wy;
      wxx += m.wxx;
      wyy += m.wyy;
      wxy += m.wxy;
      area += m.area;
      if (m.peak > peak) peak = m.peak;
      box.x0 = std::min(box.x0, m.box.x0);
      box.y0 = std::min(box.y0, m.box.y0);
      box.x1 = std::max(box.x1, m.box.x1);
      box.y1 = std::max(box.y1, m.box.y1);
    }
  };
  int FindRoot(int label);
  // The straight sides of masked rectangles that cut the blob in `box` (at most 4 walls in all,
  // with the image's edges); false when the blob touches no masked pixel.
  bool MaskWallsBeside(const PixelBox& box, std::vector<PixelWall>* walls) const;
  // The predictions inside `box` grown by a pixel, or null if none.
  const std::vector<Vec2d>* PredictedIn(const PixelBox& box, const std::vector<Vec2d>& predicted_px);

  BlobDetectorOptions options_;
  BlobDetectorStats stats_;
  std::vector<Run> previous_runs_, current_runs_;
  std::vector<int> parent_;
  std::vector<Moments> moments_;
  ImageMask mask_;
  MaskedRows mask_rows_;        // mask_ for the image size last seen
  int mask_width_ = 0, mask_height_ = 0;
  std::vector<PixelWall> walls_;
  std::vector<Vec2d> predicted_in_blob_;
  BlobSplitter splitter_;
  std::vector<SplitMarker> split_;
};

}  // namespace irmocap
