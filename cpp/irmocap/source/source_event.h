#pragma once
// Events a live source reports beside its frames: a camera lost or back, a frame set delivered
// without some camera, a frame that arrived after its set had gone. Rare by design (a healthy
// rig reports none), so they carry a readable message.
#include <cstdint>
#include <stdexcept>
#include <string>

namespace irmocap {

enum class SourceEventKind : uint8_t {
  kCameraLost = 0,       // no frame for the loss timeout, or the device stopped answering
  kCameraRecovered = 1,  // a lost camera was re-opened and delivers frames again
  kIncompleteSet = 2,    // a frame set went out without the frame of `camera` (it never came in time)
  kLateFrame = 3,        // a frame of `camera` came after its set was delivered: discarded
  kFrameDropped = 4,     // a frame of `camera` was discarded (failed/incomplete buffer, no free buffer)
  kFrameCorrupt = 5,     // a replayed image of `camera` does not match its recorded checksum: delivered missing
};
const char* ToString(SourceEventKind kind);

// A live source's camera was lost and the source was told to stop (on_camera_loss = kStop).
class CameraLostError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// What a live source does when a camera is lost: go on with the others, or end with CameraLostError.
enum class CameraLossPolicy : uint8_t { kContinue = 0, kStop = 1 };

struct SourceEvent {
  SourceEventKind kind = SourceEventKind::kCameraLost;
  int camera = -1;           // index in the source's camera order
  std::string camera_name;   // as in the rig
  int64_t host_time_ns = 0;  // steady clock when the source noticed it
  std::string message;       // what happened and, where it helps, what to do
};

}  // namespace irmocap
