#pragma once
// Learns one camera's static bright regions from images of the empty volume (issue 15): a
// shiny surface, another camera's strobe ring, a lamp, hot pixels. What every commercial system
// does before capture ("mask visibles"), from a few seconds of recording.
//
// A pixel is static when it is at or above the detector's threshold in most frames; the static
// pixels, grown by a margin for jitter and halo, are covered by rectangles (bands of a few rows
// per region, so that a ring or a streak is not masked by its whole bounding box). A bright
// spot that stays but whose centre wanders is a marker held still (someone in the volume), not
// a reflection: it is left unmasked and counted. A frame is empty when every blob in it lies in
// a masked region.
#include <cstdint>
#include <string>
#include <vector>

#include "irmocap/camera/image_mask.h"
#include "irmocap/detect/blob_detector.h"
#include "irmocap/source/frame.h"

namespace irmocap {

struct StaticMaskOptions {
  int threshold = 20;                // the detector's threshold (grey level)
  double min_bright_fraction = 0.5;  // a pixel bright in at least this fraction of the frames is static
  int margin_px = 2;                 // the static pixels grown by this many pixels
  double max_wander_px = 0.5;        // a spot whose centre moves more than this (RMS) is a marker, not masked
  int band_rows = 4;                 // rows per masking rectangle
  void Check() const;                // throws std::invalid_argument naming the field and its range
};

struct StaticMaskResult {
  ImageMask mask;
  int64_t masked_pixels = 0;
  uint64_t frames = 0;
  size_t static_regions = 0;    // masked regions (grown static pixels, 8-connected)
  size_t moving_spots = 0;      // spots bright in most frames whose centre wanders: not masked
  std::vector<uint8_t> empty;   // per frame: 1 when every blob in it lies in a masked region
  uint64_t EmptyFrames() const;
};

class StaticMaskLearner {
 public:
  // Frames of width x height; at most 10000 frames are counted (later ones are ignored).
  StaticMaskLearner(int width, int height, StaticMaskOptions options = {});

  // Counts the bright pixels of one frame. Throws std::invalid_argument if its size differs.
  void Add(const ImageView& image);
  uint64_t frames() const { return frames_; }
  StaticMaskResult Finish() const;

 private:
  struct Spot {  // one blob of one frame
    uint32_t frame;
    float x, y;
  };
  StaticMaskOptions options_;
  int width_, height_;
  uint64_t frames_ = 0;
  std::vector<uint16_t> bright_count_;  // per pixel: frames at or above the threshold
  BlobDetector detector_;
  std::vector<Marker2D> markers_;
  std::vector<Spot> spots_;             // every frame's blobs, for the empty frames and the wander
  std::vector<uint8_t> crowded_;        // per frame: too many blobs to keep (not empty)
};

}  // namespace irmocap
