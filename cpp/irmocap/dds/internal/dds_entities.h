#pragma once
// The Cyclone DDS entities camera nodes and the dds: source share: a participant on a domain,
// the camera-frames topic, reliable keep-last QoS. Private to the dds layer.
#include <dds/dds.h>

#include <string>

namespace irmocap::dds_internal {

constexpr const char* kCameraFramesTopic = "irmocap/camera_frames";
constexpr int kHistoryDepth = 64;  // samples kept per camera (instance) by writer and reader

// Throws std::runtime_error "<what>: <dds error>" when `rc` is a DDS error (negative).
dds_entity_t Check(dds_entity_t rc, const std::string& what);

// A participant on `domain` with the camera-frames topic; deletes everything it made.
class Participant {
 public:
  explicit Participant(int domain);
  ~Participant();
  Participant(const Participant&) = delete;
  Participant& operator=(const Participant&) = delete;

  dds_entity_t participant() const { return participant_; }
  dds_entity_t topic() const { return topic_; }
  // Reliable, keep the last kHistoryDepth samples per camera: a slow reader loses the oldest
  // frames, a writer never waits for it.
  dds_qos_t* NewQos() const;

 private:
  dds_entity_t participant_ = 0;
  dds_entity_t topic_ = 0;
};

}  // namespace irmocap::dds_internal
