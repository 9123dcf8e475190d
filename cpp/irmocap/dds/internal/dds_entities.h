#pragma once
// The Cyclone DDS entities camera nodes and the dds: source share: a participant on a domain,
// the camera-frames topic, reliable keep-last QoS. Private to the dds layer.
#include <dds/dds.h>

#include <string>

namespace irmocap::dds_internal {

constexpr const char* kCameraFramesTopic = "irmocap/camera_frames";
constexpr const char* kImageRequestsTopic = "irmocap/image_requests";
constexpr const char* kCameraImagesTopic = "irmocap/camera_images";
constexpr int kHistoryDepth = 64;  // samples kept per camera (instance) by writer and reader

// "host:pid": names this process to the others on the domain (messages, image requests).
std::string HostPid();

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
  // frames, a writer never waits for it; transient-local (a reader that matches a moment late
  // still gets them).
  dds_qos_t* NewQos() const;
  // Another topic on this participant (deleted with it); throws when it cannot be made.
  dds_entity_t MakeTopic(const dds_topic_descriptor_t* type, const char* name) const;
  // Images (camera_frames.idl: CameraImage): reliable, the last image per camera only: a slow
  // reader gets the newest, a writer never waits for it.
  static dds_qos_t* NewImageQos();
  // Image requests: reliable, the last request per requester and camera, kept for nodes that start
  // later (transient-local).
  static dds_qos_t* NewRequestQos();

 private:
  dds_entity_t participant_ = 0;
  dds_entity_t topic_ = 0;
};

}  // namespace irmocap::dds_internal
