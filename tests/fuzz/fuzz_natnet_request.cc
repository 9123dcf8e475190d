// The NatNet server's request parser: any datagram is parsed or refused, and what it accepts
// lies within the datagram.
#include <span>

#include "fuzz_file.h"
#include "irmocap/net/natnet_packets.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const auto request = irmocap::natnet::ParseRequest(std::span<const uint8_t>(data, size));
  if (request) {
    const std::string_view text = irmocap::natnet::PayloadString(*request);
    if (text.size() > size) irmocap::fuzz::Fail("a payload longer than the datagram");
  }
  return 0;
}
