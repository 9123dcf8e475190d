#include "irmocap/net/natnet_packets.h"

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstring>
#include <numbers>

#include "irmocap/skeleton/joint_rotations.h"

namespace irmocap::natnet {
namespace {

static_assert(std::endian::native == std::endian::little, "NatNet is little-endian; add byte swaps");

// Appends little-endian values; sections whose byte count precedes them are patched afterwards.
class Writer {
 public:
  explicit Writer(std::vector<uint8_t>* out) : out_(out) { out_->clear(); }
  template <typename T>
  void Put(T value) {
    const size_t at = out_->size();
    out_->resize(at + sizeof(T));
    std::memcpy(out_->data() + at, &value, sizeof(T));
  }
  void PutF(double value) { Put(static_cast<float>(value)); }
  void PutVec(const Vec3d& v) {
    PutF(v.x);
    PutF(v.y);
    PutF(v.z);
  }
  void PutQuat(const Quatd& q) {  // NatNet order: qx, qy, qz, qw
    PutF(q.x);
    PutF(q.y);
    PutF(q.z);
    PutF(q.w);
  }
  void PutString(std::string_view s) {  // NUL-terminated
    out_->insert(out_->end(), s.begin(), s.end());
    out_->push_back(0);
  }
  void PutFixedString(std::string_view s, size_t bytes) {  // NUL-padded, always terminated
    const size_t n = std::min(s.size(), bytes - 1);
    out_->insert(out_->end(), s.begin(), s.begin() + static_cast<std::ptrdiff_t>(n));
    out_->insert(out_->end(), bytes - n, uint8_t{0});
  }
  size_t Reserve32() {  // a uint32 to fill later; returns its position
    const size_t at = out_->size();
    Put<uint32_t>(0);
    return at;
  }
  void Patch32(size_t at, uint32_t value) { std::memcpy(out_->data() + at, &value, sizeof(value)); }
  // Fills a byte count reserved at `at` with the bytes written after it.
  void PatchSize(size_t at) { Patch32(at, static_cast<uint32_t>(out_->size() - at - 4)); }
  void Header(uint16_t id) {
    Put<uint16_t>(id);
    Put<uint16_t>(0);
  }
  void FinishHeader() {  // payload bytes into the header
    const uint16_t n = static_cast<uint16_t>(std::min<size_t>(out_->size() - kHeaderBytes, 0xFFFF));
    std::memcpy(out_->data() + 2, &n, sizeof(n));
  }
  size_t size() const { return out_->size(); }

 private:
  std::vector<uint8_t>* out_;
};

const Quatd& YUpFromZUp() {
  static const Quatd q = glm::angleAxis(-std::numbers::pi / 2.0, glm::dvec3(1.0, 0.0, 0.0));
  return q;
}

void PutRigidBody(Writer& w, int32_t id, const Vec3d& position_m, const Quatd& rotation, double error_m, bool tracked) {
  w.Put<int32_t>(id);
  w.PutVec(position_m);
  w.PutQuat(rotation);
  w.PutF(error_m);
  w.Put<int16_t>(tracked ? 0x01 : 0x00);
}

// A rigid body (or bone) description (NatNet 4.1: no quaternion), then its markers: the offsets
// (metres, in the body's axes, which turn with the world: C o), the active labels (0: passive
// markers) and, since 4.0, the names.
void PutRigidBodyDescription(Writer& w, std::string_view name, int32_t id, int32_t parent_id, const Vec3d& offset_m,
                             std::span<const StreamBodyMarker> markers = {}, UpAxis axis = UpAxis::kY) {
  w.PutString(name);
  w.Put<int32_t>(id);
  w.Put<int32_t>(parent_id);
  w.PutVec(offset_m);
  w.Put<int32_t>(static_cast<int32_t>(markers.size()));
  for (const StreamBodyMarker& m : markers) w.PutVec(ToNatNetPosition(m.offset_mm, axis));
  for (size_t i = 0; i < markers.size(); ++i) w.Put<int32_t>(0);
  for (const StreamBodyMarker& m : markers) w.PutString(m.name);
}

}  // namespace

std::optional<Request> ParseRequest(std::span<const uint8_t> datagram) {
  if (datagram.size() < kHeaderBytes) return std::nullopt;
  uint16_t id = 0, bytes = 0;
  std::memcpy(&id, datagram.data(), 2);
  std::memcpy(&bytes, datagram.data() + 2, 2);
  if (datagram.size() - kHeaderBytes < bytes) return std::nullopt;
  return Request{id, datagram.subspan(kHeaderBytes, bytes)};
}

std::string_view PayloadString(const Request& request) {
  const auto* begin = reinterpret_cast<const char*>(request.payload.data());
  const auto* nul = static_cast<const char*>(std::memchr(begin, 0, request.payload.size()));
  return std::string_view(begin, nul ? static_cast<size_t>(nul - begin) : request.payload.size());
}

Layout Layout::FromDescription(const StreamDescription& description) {
  Layout layout;
  const size_t num_labels = description.marker_labels.size();
  layout.owner_of_label.assign(num_labels, 0);
  auto set_of = [&](std::string_view set_name) {
    std::vector<int32_t> labels;
    for (size_t i = 0; i < num_labels; ++i) {
      const std::string& label = description.marker_labels[i];
      if (label.size() > set_name.size() && label.compare(0, set_name.size(), set_name) == 0 &&
          label[set_name.size()] == ':')
        labels.push_back(static_cast<int32_t>(i + 1));
    }
    return labels;
  };
  for (size_t b = 0; b < description.rigid_bodies.size(); ++b) {
    MarkerSet set{description.rigid_bodies[b], set_of(description.rigid_bodies[b])};
    for (int32_t label : set.labels) layout.owner_of_label[static_cast<size_t>(label - 1)] = static_cast<int32_t>(b + 1);
    layout.marker_sets.push_back(std::move(set));
  }
  const std::vector<std::string> skeletons = description.SkeletonNames();
  for (size_t k = 0; k < skeletons.size(); ++k) {
    layout.marker_sets.push_back(MarkerSet{skeletons[k], set_of(skeletons[k])});
    layout.skeleton_ids.push_back(static_cast<int32_t>(description.rigid_bodies.size() + 1 + k));
  }
  MarkerSet all{"all", {}};
  for (size_t i = 0; i < num_labels; ++i) all.labels.push_back(static_cast<int32_t>(i + 1));
  layout.marker_sets.push_back(std::move(all));
  for (size_t j = 0; j < kNumJoints; ++j) {
    const auto parent = ParentOf(static_cast<Joint>(j));
    layout.bone_parent[j] = parent ? static_cast<int32_t>(*parent) + 1 : 0;
  }
  return layout;
}

BoneOffsets BoneOffsetsFromFrame(const StreamSkeleton& frame) {
  BoneOffsets offsets{};
  if (!frame.has_skeleton) return offsets;
  for (size_t j = 0; j < kNumJoints; ++j) {
    const auto parent = ParentOf(static_cast<Joint>(j));
    if (!parent || !frame.joint_known[j]) continue;
    const size_t p = static_cast<size_t>(*parent);
    if (!frame.joint_known[p]) continue;
    offsets[j] = glm::inverse(frame.joint_rotation[p]) * (frame.joint_mm[j] - frame.joint_mm[p]) * 1e-3;
  }
  return offsets;
}

Vec3d ToNatNetPosition(const Vec3d& position_mm, UpAxis axis) {
  const Vec3d m = position_mm * 1e-3;
  return axis == UpAxis::kY ? Vec3d(m.x, m.z, -m.y) : m;
}

Quatd ToNatNetRotation(const Quatd& world_from_body, UpAxis axis) {
  if (axis == UpAxis::kZ) return world_from_body;
  return YUpFromZUp() * world_from_body * glm::conjugate(YUpFromZUp());
}

Quatd ToNatNetJointRotation(const Quatd& world_from_joint, UpAxis axis) {
  return axis == UpAxis::kY ? YUpFromZUp() * world_from_joint : world_from_joint;
}

void EncodeServerInfo(const ServerInfo& info, std::vector<uint8_t>* out) {
  Writer w(out);
  w.Header(kServerInfo);
  w.PutFixedString(info.application_name, 256);
  for (uint8_t v : info.server_version) w.Put<uint8_t>(v);
  w.Put<uint8_t>(kVersionMajor);
  w.Put<uint8_t>(kVersionMinor);
  w.Put<uint8_t>(0);
  w.Put<uint8_t>(0);
  w.Put<uint64_t>(1'000'000'000);  // HighResClockFrequency: timestamps are nanoseconds
  w.Put<uint16_t>(info.data_port);
  w.Put<uint8_t>(info.multicast ? 1 : 0);
  for (uint8_t v : info.multicast_group) w.Put<uint8_t>(v);
  w.FinishHeader();
}

void EncodeModelDefinitions(const StreamDescription& description, const Layout& layout,
                            const std::vector<BoneOffsets>& offsets, UpAxis up_axis, std::vector<uint8_t>* out) {
  Writer w(out);
  w.Header(kModelDef);
  const size_t count_at = w.Reserve32();
  uint32_t count = 0;
  for (const Layout::MarkerSet& set : layout.marker_sets) {
    w.Put<int32_t>(0);  // marker set
    const size_t size_at = w.Reserve32();
    w.PutString(set.name);
    w.Put<int32_t>(static_cast<int32_t>(set.labels.size()));
    for (int32_t label : set.labels) {
      std::string_view name = description.marker_labels[static_cast<size_t>(label - 1)];
      if (set.name != "all" && name.size() > set.name.size()) name.remove_prefix(set.name.size() + 1);
      w.PutString(name);
    }
    w.PatchSize(size_at);
    ++count;
  }
  for (size_t b = 0; b < description.rigid_bodies.size(); ++b) {
    w.Put<int32_t>(1);  // rigid body
    const size_t size_at = w.Reserve32();
    const auto markers = b < description.rigid_body_markers.size() ? std::span(description.rigid_body_markers[b])
                                                                    : std::span<const StreamBodyMarker>{};
    PutRigidBodyDescription(w, description.rigid_bodies[b], static_cast<int32_t>(b + 1), -1, Vec3d(0.0), markers,
                            up_axis);
    w.PatchSize(size_at);
    ++count;
  }
  const std::vector<std::string> skeletons = description.SkeletonNames();
  for (size_t k = 0; k < layout.skeleton_ids.size() && k < skeletons.size(); ++k) {
    w.Put<int32_t>(2);  // skeleton
    const size_t size_at = w.Reserve32();
    w.PutString(skeletons[k]);
    w.Put<int32_t>(layout.skeleton_ids[k]);
    w.Put<int32_t>(static_cast<int32_t>(kNumJoints));
    for (size_t j = 0; j < kNumJoints; ++j) {
      PutRigidBodyDescription(w, JointName(static_cast<Joint>(j)), static_cast<int32_t>(j + 1), layout.bone_parent[j],
                              k < offsets.size() ? offsets[k][j] : Vec3d(0.0));
    }
    w.PatchSize(size_at);
    ++count;
  }
  w.Patch32(count_at, count);
  w.FinishHeader();
}

size_t EncodeFrame(const StreamFrame& frame, const Layout& layout, const EncodeOptions& options,
                   int64_t transmit_host_ns, std::vector<uint8_t>* out) {
  const UpAxis axis = options.up_axis;
  const size_t num_labels = layout.owner_of_label.size();
  // Labelled marker positions by label (the last one wins if a label repeats).
  thread_local std::vector<const Vec3d*> by_label;
  by_label.assign(num_labels, nullptr);
  for (const StreamMarker& m : frame.markers)
    if (m.id >= 1 && static_cast<size_t>(m.id) <= num_labels) by_label[static_cast<size_t>(m.id - 1)] = &m.position_mm;

  size_t max_markers = frame.markers.size();
  size_t left_out = 0;
  for (;;) {
    Writer w(out);
    w.Header(kFrameOfData);
    w.Put<int32_t>(static_cast<int32_t>(frame.frame_number));
    // Marker sets.
    w.Put<int32_t>(static_cast<int32_t>(layout.marker_sets.size()));
    size_t size_at = w.Reserve32();
    for (const Layout::MarkerSet& set : layout.marker_sets) {
      w.PutString(set.name);
      w.Put<int32_t>(static_cast<int32_t>(set.labels.size()));
      for (int32_t label : set.labels) {
        const Vec3d* p = by_label[static_cast<size_t>(label - 1)];
        w.PutVec(p ? ToNatNetPosition(*p, axis) : Vec3d(0.0));
      }
    }
    w.PatchSize(size_at);
    // Legacy "other" (unlabelled) markers.
    const size_t other_count_at = w.Reserve32();
    size_at = w.Reserve32();
    uint32_t others = 0;
    for (size_t i = 0; i < max_markers; ++i) {
      const StreamMarker& m = frame.markers[i];
      if (m.id >= 1 && static_cast<size_t>(m.id) <= num_labels) continue;
      w.PutVec(ToNatNetPosition(m.position_mm, axis));
      ++others;
    }
    w.Patch32(other_count_at, others);
    w.PatchSize(size_at);
    // Rigid bodies.
    w.Put<int32_t>(static_cast<int32_t>(frame.rigid_bodies.size()));
    size_at = w.Reserve32();
    for (const StreamRigidBody& b : frame.rigid_bodies) {
      PutRigidBody(w, b.id, ToNatNetPosition(b.position_mm, axis), ToNatNetRotation(b.rotation, axis), b.error_mm * 1e-3,
                   b.tracked);
    }
    w.PatchSize(size_at);
    // Skeletons: those of the description fitted in this frame.
    int32_t num_skeletons = 0;
    for (size_t k = 0; k < layout.skeleton_ids.size() && k < frame.NumSkeletons(); ++k)
      num_skeletons += frame.skeleton(k).has_skeleton ? 1 : 0;
    w.Put<int32_t>(num_skeletons);
    size_at = w.Reserve32();
    for (size_t k = 0; k < layout.skeleton_ids.size() && k < frame.NumSkeletons(); ++k) {
      const StreamSkeleton& skeleton = frame.skeleton(k);
      if (!skeleton.has_skeleton) continue;
      const int32_t skeleton_id = layout.skeleton_ids[k];
      w.Put<int32_t>(skeleton_id);
      w.Put<int32_t>(static_cast<int32_t>(kNumJoints));
      for (size_t j = 0; j < kNumJoints; ++j) {
        const int32_t bone_id = (skeleton_id << 16) | static_cast<int32_t>(j + 1);
        const int32_t parent_bone = layout.bone_parent[j];
        const bool known = skeleton.joint_known[j];
        if (parent_bone == 0 || !options.skeleton_local) {
          PutRigidBody(w, bone_id, ToNatNetPosition(skeleton.joint_mm[j], axis),
                       ToNatNetJointRotation(skeleton.joint_rotation[j], axis), 0.0, known);
        } else {
          const size_t p = static_cast<size_t>(parent_bone - 1);
          const Quatd parent_from_world = glm::inverse(skeleton.joint_rotation[p]);
          PutRigidBody(w, bone_id, parent_from_world * (skeleton.joint_mm[j] - skeleton.joint_mm[p]) * 1e-3,
                       parent_from_world * skeleton.joint_rotation[j], 0.0, known && skeleton.joint_known[p]);
        }
      }
    }
    w.PatchSize(size_at);
    // Assets (none).
    w.Put<int32_t>(0);
    w.Put<int32_t>(0);
    // Labelled markers: every 3D marker.
    const size_t labelled_count_at = w.Reserve32();
    size_at = w.Reserve32();
    uint32_t unlabelled_rank = 0;
    for (size_t i = 0; i < max_markers; ++i) {
      const StreamMarker& m = frame.markers[i];
      const bool labelled = m.id >= 1 && static_cast<size_t>(m.id) <= num_labels;
      const int32_t id = labelled ? (layout.owner_of_label[static_cast<size_t>(m.id - 1)] << 16) | m.id
                                  : static_cast<int32_t>(num_labels + 1 + unlabelled_rank++);
      w.Put<int32_t>(id);
      w.PutVec(ToNatNetPosition(m.position_mm, axis));
      w.PutF(options.marker_size_mm * 1e-3);
      w.Put<int16_t>(static_cast<int16_t>(0x02 | (labelled ? 0 : 0x10)));
      w.PutF(0.0);  // residual
    }
    w.Patch32(labelled_count_at, static_cast<uint32_t>(max_markers));
    w.PatchSize(size_at);
    // Force plates, devices (none).
    for (int k = 0; k < 4; ++k) w.Put<int32_t>(0);
    // Suffix.
    w.Put<uint32_t>(0);  // timecode
    w.Put<uint32_t>(0);  // timecode subframe
    w.Put<double>(static_cast<double>(frame.timestamp_ns) * 1e-9);
    w.Put<uint64_t>(static_cast<uint64_t>(frame.timestamp_ns));
    w.Put<uint64_t>(static_cast<uint64_t>(frame.processed_host_ns));
    w.Put<uint64_t>(static_cast<uint64_t>(transmit_host_ns));
    w.Put<uint32_t>(0);  // precision timestamp, seconds (not available)
    w.Put<uint32_t>(0);  // precision timestamp, fraction
    w.Put<int16_t>(0);   // params: not recording, models unchanged
    w.Put<int32_t>(0);   // end-of-data tag
    w.FinishHeader();
    if (w.size() <= kMaxPacketBytes || max_markers == 0) break;
    // Too big for one datagram: leave out the last markers (each costs up to 26 + 12 bytes).
    const size_t excess = (w.size() - kMaxPacketBytes + 37) / 38;
    const size_t drop = std::min(max_markers, std::max<size_t>(excess, 1));
    max_markers -= drop;
    left_out += drop;
  }
  return left_out;
}

void EncodeString(uint16_t id, std::string_view text, std::vector<uint8_t>* out) {
  Writer w(out);
  w.Header(id);
  w.PutString(text.substr(0, 1000));
  w.FinishHeader();
}

void EncodeResponseCode(int32_t code, std::vector<uint8_t>* out) {
  Writer w(out);
  w.Header(kResponse);
  w.Put<int32_t>(code);
  w.FinishHeader();
}

}  // namespace irmocap::natnet
