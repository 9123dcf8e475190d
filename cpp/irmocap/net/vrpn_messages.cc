#include "irmocap/net/vrpn_messages.h"

#include <bit>
#include <cstring>

#include "irmocap/util/check.h"

namespace irmocap::vrpn {

void PutU32(uint8_t* p, uint32_t v) {
  p[0] = static_cast<uint8_t>(v >> 24);
  p[1] = static_cast<uint8_t>(v >> 16);
  p[2] = static_cast<uint8_t>(v >> 8);
  p[3] = static_cast<uint8_t>(v);
}
uint32_t GetU32(const uint8_t* p) {
  return (uint32_t{p[0]} << 24) | (uint32_t{p[1]} << 16) | (uint32_t{p[2]} << 8) | uint32_t{p[3]};
}
void PutU64(uint8_t* p, uint64_t v) {
  PutU32(p, static_cast<uint32_t>(v >> 32));
  PutU32(p + 4, static_cast<uint32_t>(v));
}
uint64_t GetU64(const uint8_t* p) { return (uint64_t{GetU32(p)} << 32) | GetU32(p + 4); }
void PutF64(uint8_t* p, double v) { PutU64(p, std::bit_cast<uint64_t>(v)); }
double GetF64(const uint8_t* p) { return std::bit_cast<double>(GetU64(p)); }

TimeVal TimeValFromNs(int64_t ns) {
  int64_t seconds = ns / 1'000'000'000;
  int64_t rest_ns = ns % 1'000'000'000;
  if (rest_ns < 0) {  // floor, so that microseconds stay in 0..999999
    rest_ns += 1'000'000'000;
    --seconds;
  }
  return TimeVal{static_cast<int32_t>(seconds), static_cast<int32_t>(rest_ns / 1000)};
}

std::array<uint8_t, kCookieSize> MakeCookie() {
  std::array<uint8_t, kCookieSize> cookie{};
  const std::string text = StrCat(kMagic, "  0");  // log mode 0: we ask the peer not to log
  std::memcpy(cookie.data(), text.data(), text.size());
  return cookie;
}

std::string CheckCookie(std::span<const uint8_t> cookie) {
  if (cookie.size() < kCookieSize) return "cookie shorter than 24 bytes";
  const std::string_view text(reinterpret_cast<const char*>(cookie.data()), kMagic.size());
  if (text.substr(0, kMajorPrefix.size()) != kMajorPrefix) {
    std::string shown;
    for (char c : text) shown += (c >= 32 && c < 127) ? c : '?';
    return StrCat("not a VRPN 07 cookie (got '", shown, "', want '", kMagic, "')");
  }
  const uint8_t mode = cookie[kMagic.size() + 2];
  if (mode < '0' || mode > '3') return "invalid log mode in the cookie";
  return {};
}

std::optional<MessageHeader> ParseHeader(std::span<const uint8_t> bytes, std::string* error) {
  if (bytes.size() < kHeaderSize) {
    *error = "truncated header";
    return std::nullopt;
  }
  MessageHeader h;
  h.length = GetU32(bytes.data());
  h.time.seconds = static_cast<int32_t>(GetU32(bytes.data() + 4));
  h.time.microseconds = static_cast<int32_t>(GetU32(bytes.data() + 8));
  h.sender = static_cast<int32_t>(GetU32(bytes.data() + 12));
  h.type = static_cast<int32_t>(GetU32(bytes.data() + 16));
  h.sequence = GetU32(bytes.data() + 20);
  if (h.length < kHeaderSize) {
    *error = StrCat("message length ", h.length, " is shorter than its header");
    return std::nullopt;
  }
  if (h.length > kMaxMessageBytes) {
    *error = StrCat("message length ", h.length, " exceeds ", kMaxMessageBytes, " bytes");
    return std::nullopt;
  }
  return h;
}

void AppendMessage(std::vector<uint8_t>& out, TimeVal time, int32_t sender, int32_t type,
                   std::span<const uint8_t> payload, uint32_t sequence) {
  const size_t start = out.size();
  out.resize(start + kHeaderSize + Padded(payload.size()), 0);
  uint8_t* p = out.data() + start;
  PutU32(p, static_cast<uint32_t>(kHeaderSize + payload.size()));
  PutU32(p + 4, static_cast<uint32_t>(time.seconds));
  PutU32(p + 8, static_cast<uint32_t>(time.microseconds));
  PutU32(p + 12, static_cast<uint32_t>(sender));
  PutU32(p + 16, static_cast<uint32_t>(type));
  PutU32(p + 20, sequence);
  if (!payload.empty()) std::memcpy(p + kHeaderSize, payload.data(), payload.size());
}

void AppendDescription(std::vector<uint8_t>& out, int32_t kind, int32_t id, std::string_view name, TimeVal time,
                       uint32_t sequence) {
  IRMOCAP_CHECK(name.size() <= kMaxNameBytes) << name;
  std::array<uint8_t, 4 + kMaxNameBytes + 1> payload{};
  const uint32_t length_with_nul = static_cast<uint32_t>(name.size() + 1);
  PutU32(payload.data(), length_with_nul);
  std::memcpy(payload.data() + 4, name.data(), name.size());
  AppendMessage(out, time, id, kind, std::span<const uint8_t>(payload.data(), 4 + length_with_nul), sequence);
}

std::optional<std::string> ParseDescription(std::span<const uint8_t> payload) {
  if (payload.size() < 4 || payload.size() > 4 + kMaxNameBytes + 1) return std::nullopt;
  const uint32_t length = GetU32(payload.data());  // includes the NUL
  if (length == 0 || length > payload.size() - 4) return std::nullopt;
  std::string name(reinterpret_cast<const char*>(payload.data() + 4), length);
  if (name.back() == '\0') name.pop_back();
  if (name.find('\0') != std::string::npos) return std::nullopt;
  return name;
}

std::array<uint8_t, 64> EncodePosQuat(const PosQuat& pose) {
  std::array<uint8_t, 64> b{};
  PutU32(b.data(), static_cast<uint32_t>(pose.sensor));  // then 4 bytes of padding
  for (int i = 0; i < 3; ++i) PutF64(b.data() + 8 + 8 * i, pose.position[i]);
  for (int i = 0; i < 4; ++i) PutF64(b.data() + 32 + 8 * i, pose.quat_xyzw[i]);
  return b;
}

std::optional<PosQuat> DecodePosQuat(std::span<const uint8_t> payload) {
  if (payload.size() < 64) return std::nullopt;
  PosQuat pose;
  pose.sensor = static_cast<int32_t>(GetU32(payload.data()));
  for (int i = 0; i < 3; ++i) pose.position[i] = GetF64(payload.data() + 8 + 8 * i);
  for (int i = 0; i < 4; ++i) pose.quat_xyzw[i] = GetF64(payload.data() + 32 + 8 * i);
  return pose;
}

std::array<uint8_t, 16> EncodeFrame(uint64_t frame_number, int64_t timestamp_ns) {
  std::array<uint8_t, 16> b{};
  PutU64(b.data(), frame_number);
  PutU64(b.data() + 8, static_cast<uint64_t>(timestamp_ns));
  return b;
}

std::optional<std::pair<uint64_t, int64_t>> DecodeFrame(std::span<const uint8_t> payload) {
  if (payload.size() < 16) return std::nullopt;
  return std::make_pair(GetU64(payload.data()), static_cast<int64_t>(GetU64(payload.data() + 8)));
}

}  // namespace irmocap::vrpn
