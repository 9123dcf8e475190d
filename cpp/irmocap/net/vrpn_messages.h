#pragma once
// The VRPN wire format (VRPN 07.xx, TCP), written from VRPN's documented protocol, for the tracker
// server and for tests that play the client:
//   - The connection opens with a 24-byte "magic cookie" from each side: "vrpn: ver. 07.35", two
//     spaces, the remote log mode as a digit ('0' = no logging), zero padding. Peers accept any
//     minor version ("vrpn: ver. 07." must match).
//   - Then messages, each a 24-byte header of six big-endian 32-bit words (total length = header +
//     unpadded payload, time seconds, time microseconds, sender id, type id, sequence number),
//     then the payload zero-padded to a multiple of 8 bytes.
//   - Negative type ids are system messages: -1 describes a sender, -2 a type (header sender field
//     = the id described; payload = int32 length of the name including its NUL, the name, NUL).
//     The receiving side maps names to its own ids, so each side numbers its senders and types freely.
//   - "vrpn_Tracker Pos_Quat": int32 sensor, int32 padding, position 3 doubles, quaternion
//     4 doubles (x, y, z, w), all big-endian (64 bytes).
#include <array>
#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "irmocap/geometry/types.h"
#include "irmocap/net/stream_frame.h"

namespace irmocap::vrpn {

inline constexpr uint16_t kDefaultPort = 3883;
inline constexpr size_t kCookieSize = 24;
inline constexpr size_t kHeaderSize = 24;
inline constexpr size_t kAlign = 8;
inline constexpr size_t kMaxMessageBytes = 64000;  // VRPN's TCP buffer: a longer message is refused
inline constexpr size_t kMaxNameBytes = 99;        // VRPN names are char[100] with their NUL
inline constexpr std::string_view kMagic = "vrpn: ver. 07.35";
inline constexpr std::string_view kMajorPrefix = "vrpn: ver. 07.";

inline constexpr int32_t kSenderDescription = -1;
inline constexpr int32_t kTypeDescription = -2;
inline constexpr int32_t kUdpDescription = -3;
inline constexpr int32_t kLogDescription = -4;
inline constexpr int32_t kDisconnectMessage = -5;

inline constexpr std::string_view kPosQuatType = "vrpn_Tracker Pos_Quat";
inline constexpr std::string_view kPingType = "vrpn_Base ping_message";
inline constexpr std::string_view kPongType = "vrpn_Base pong_message";
// irmocap's own message, one per frame before the frame's poses: uint64 frame number and int64
// mid-exposure timestamp in ns, big-endian (16 bytes). Clients that do not know it ignore it.
inline constexpr std::string_view kFrameType = "irmocap frame";

struct TimeVal {
  int32_t seconds = 0;
  int32_t microseconds = 0;  // 0..999999
};
TimeVal TimeValFromNs(int64_t ns);

struct MessageHeader {
  uint32_t length = 0;  // header + unpadded payload
  TimeVal time;
  int32_t sender = 0;
  int32_t type = 0;
  uint32_t sequence = 0;
  size_t PayloadBytes() const { return length - kHeaderSize; }
};

inline size_t Padded(size_t n) { return (n + kAlign - 1) / kAlign * kAlign; }

std::array<uint8_t, kCookieSize> MakeCookie();
// Empty when the peer's cookie is acceptable (same major version, a valid log mode), otherwise
// what is wrong with it.
std::string CheckCookie(std::span<const uint8_t> cookie);

// Parses a header (24 bytes); nullopt with `error` set when the length field is impossible.
std::optional<MessageHeader> ParseHeader(std::span<const uint8_t> bytes, std::string* error);

// Appends one message (header + payload + padding) to `out`.
void AppendMessage(std::vector<uint8_t>& out, TimeVal time, int32_t sender, int32_t type,
                   std::span<const uint8_t> payload, uint32_t sequence);
// A sender (kind = kSenderDescription) or type (kTypeDescription) description of `id` = `name`.
void AppendDescription(std::vector<uint8_t>& out, int32_t kind, int32_t id, std::string_view name, TimeVal time,
                       uint32_t sequence);
// Name in a description payload; nullopt when malformed.
std::optional<std::string> ParseDescription(std::span<const uint8_t> payload);

struct PosQuat {
  int32_t sensor = 0;
  std::array<double, 3> position{};
  std::array<double, 4> quat_xyzw{};
};
std::array<uint8_t, 64> EncodePosQuat(const PosQuat& pose);
std::optional<PosQuat> DecodePosQuat(std::span<const uint8_t> payload);

std::array<uint8_t, 16> EncodeFrame(uint64_t frame_number, int64_t timestamp_ns);
// (frame number, timestamp ns)
std::optional<std::pair<uint64_t, int64_t>> DecodeFrame(std::span<const uint8_t> payload);

// Big-endian helpers.
void PutU32(uint8_t* p, uint32_t v);
uint32_t GetU32(const uint8_t* p);
void PutU64(uint8_t* p, uint64_t v);
uint64_t GetU64(const uint8_t* p);
void PutF64(uint8_t* p, double v);
double GetF64(const uint8_t* p);

}  // namespace irmocap::vrpn
