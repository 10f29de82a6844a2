// The DDS sample converters (common/dds/src/convert.cpp, from_msg) on wire samples built from
// a fuzzed buffer exactly as a Reader gets them from the network: dds_stream_normalize_data()
// validates the buffer (what Cyclone's ddsi_serdata_from_ser does on receipt), then
// detail::read_cdr() (common/dds/src/checked_read.cpp, what Reader<T> runs on every sample it
// takes) turns it into the C sample that from_msg() sees, or refuses it with a reason.
// Input: byte 0 selects the topic (low 2 bits: RobotKeyframe, HumanKeyframe, LandmarkUpdate,
// AgentStatus), byte 1 the encoding (bit 0: XCDR2, bit 1: byte-swapped), the rest is the
// CDR payload. An accepted sample must survive to_msg() and be accepted again.
// No participant is created.
#include <cstdint>
#include <cstring>
#include <vector>

#include <dds/ddsi/ddsi_cdrstream.h>

#include "fuzz_support.hpp"

#include "parallax/dds/checked_read.hpp"
#include "parallax/dds/convert.hpp"

namespace {

using namespace parallax;

template <class T>
void decode(std::vector<unsigned char>& buf, std::uint32_t xcdr, bool bswap) {
  const dds_topic_descriptor_t* desc = dds::TopicTraits<T>::descriptor();
  const auto size = static_cast<std::uint32_t>(buf.size());
  std::uint32_t off = 0;
  if (!dds_stream_normalize_data(reinterpret_cast<char*>(buf.data()), &off, size, bswap, xcdr, desc->m_ops)) return;
  dds::Owned<T> sample;
  std::vector<unsigned char> scratch;
  const std::string refused = dds::detail::read_cdr(buf.data(), size, xcdr, desc->m_ops, sample.get(), scratch);
  if (!refused.empty()) return;
  auto decoded = dds::from_msg(*sample);
  if (!decoded) {
    if (decoded.reason().empty()) __builtin_trap();  // a rejection always says why
    return;
  }
  // What was accepted can be sent again (RAW images) and is accepted again.
  const auto again = dds::from_msg(*dds::to_msg(decoded.value()));
  if (!again) __builtin_trap();
}

}  // namespace

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  fuzz::quiet();
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size < 2 || size > (std::size_t{1} << 22)) return 0;
  const int topic = data[0] & 3;
  // XCDR version (ddsi q_protocol.h CDR_ENC_VERSION_1/2)
  const std::uint32_t xcdr = (data[1] & 1) ? 2u : 1u;
  const bool bswap = (data[1] & 2) != 0;
  // A heap copy (normalize swaps bytes in place), aligned like a received serdata; never a
  // null pointer, even for an empty payload.
  std::vector<unsigned char> buf(size - 2 + 1);
  std::memcpy(buf.data(), data + 2, size - 2);
  buf.pop_back();
  switch (topic) {
    case 0: decode<parallax_RobotKeyframe>(buf, xcdr, bswap); break;
    case 1: decode<parallax_HumanKeyframe>(buf, xcdr, bswap); break;
    case 2: decode<parallax_LandmarkUpdate>(buf, xcdr, bswap); break;
    default: decode<parallax_AgentStatus>(buf, xcdr, bswap); break;
  }
  return 0;
}
