// The VRPN server's parsers of what a client sends: cookie, message header, description.
#include <span>
#include <string>

#include "fuzz_file.h"
#include "irmocap/net/vrpn_messages.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::span<const uint8_t> bytes(data, size);
  if (size >= irmocap::vrpn::kCookieSize) irmocap::vrpn::CheckCookie(bytes.first(irmocap::vrpn::kCookieSize));
  std::string error;
  if (size >= irmocap::vrpn::kHeaderSize) {
    const auto header = irmocap::vrpn::ParseHeader(bytes.first(irmocap::vrpn::kHeaderSize), &error);
    if (!header && error.empty()) irmocap::fuzz::Fail("a refused header without a reason");
  }
  const auto name = irmocap::vrpn::ParseDescription(bytes);
  if (name && name->size() > size) irmocap::fuzz::Fail("a description longer than its payload");
  return 0;
}
