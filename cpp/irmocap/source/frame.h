#pragma once
// One camera image (Frame) and one synchronized set of them (FrameSet), in rig camera order.
#include <cstdint>
#include <memory>
#include <vector>

namespace irmocap {

struct Marker2D;  // detect/marker2d.h; only pointed to here (the source layer sits below detect)

// A read-only view of an 8-bit grey image; `stride` is bytes per row.
struct ImageView {
  const uint8_t* data = nullptr;
  int width = 0;
  int height = 0;
  int stride = 0;

  bool empty() const { return data == nullptr; }
  const uint8_t* Row(int y) const { return data + static_cast<ptrdiff_t>(y) * stride; }
  uint8_t At(int x, int y) const { return Row(y)[x]; }
};

// Pixel storage owned by a frame pool; reused frame after frame.
struct FrameBuffer {
  int width = 0;
  int height = 0;
  std::vector<uint8_t> pixels;  // width * height, row-major, no padding

  FrameBuffer() = default;
  FrameBuffer(int w, int h) : width(w), height(h), pixels(static_cast<size_t>(w) * static_cast<size_t>(h)) {}
  uint8_t* data() { return pixels.data(); }
  ImageView View() const { return ImageView{pixels.data(), width, height, width}; }
};

struct Frame {
  uint64_t index = 0;        // frame number within the stream
  int64_t timestamp_ns = 0;  // mid-exposure time, session clock (recorded or device clock)
  int64_t host_timestamp_ns = 0;  // steady clock when the source delivered it
  bool valid = false;        // false: this camera delivered nothing for this set (dropped, lost); no image
  uint64_t device_frame_id = 0;  // live cameras: the camera's own frame/trigger id (else 0)
  std::shared_ptr<const FrameBuffer> buffer;  // keeps the pixels alive; returns to the pool when released
  ImageView image;
  // A source of centroids instead of pixels (camera nodes, "dds:"): the blobs its host detected
  // (pixel and detector columns; `undistorted` is the solver's to fill). The detect stage takes
  // them instead of scanning an image. Null for image sources.
  std::shared_ptr<const std::vector<Marker2D>> markers2d;
  // A camera node's frame may carry its image too (sent on request, at a low rate): then `image`
  // and `buffer` are set beside markers2d, and the blobs are still what the detect stage takes.
  // Steady clock on the capturing host when the frame was captured (camera nodes on this machine
  // share the clock: latency from capture to result); 0 when unknown.
  int64_t captured_host_ns = 0;
};

struct FrameSet {
  uint64_t index = 0;
  std::vector<Frame> frames;  // one per rig camera, in rig order
};

// Counters every source keeps; live sources count drops, replay sources never drop.
struct SourceStats {
  uint64_t delivered = 0;       // frame sets handed to the consumer
  uint64_t dropped = 0;         // frame sets lost (queue full, incomplete set, camera drop)
  uint64_t pool_underruns = 0;  // times no free buffer was available when one was needed
  // Live cameras (zero for replay and synthetic sources):
  uint64_t incomplete_sets = 0;     // sets delivered (or dropped) without some active camera
  uint64_t late_frames = 0;         // frames that came after their set had gone (discarded)
  uint64_t failed_buffers = 0;      // camera buffers with an error status (discarded)
  uint64_t incomplete_buffers = 0;  // camera buffers with missing packets (discarded)
  uint64_t cameras_lost = 0;        // times a camera was lost
  uint64_t cameras_recovered = 0;   // times a lost camera came back
  // Camera nodes ("dds:"): what a node sent that could be no camera's and was refused -- blobs
  // not finite, beyond any image (|x|, |y| > 1e5 px) or past 4096 in one frame, and images whose
  // size does not add up (or beyond 64 Mpx). A broken or hostile node; the rest of its frame is used.
  uint64_t rejected_blobs = 0;
  uint64_t rejected_images = 0;
  // Images a camera node sent on request (dds: images=N) that came after their frame set had gone.
  uint64_t late_images = 0;
};

}  // namespace irmocap
