#pragma once
/// Raw CDR messages for tests of what a reader does with a malformed one: Cyclone's own XCDR2
/// serializer, a payload cut short with its DHEADER saying so (an older writer with fewer
/// members when cut at a member boundary, a malformed message otherwise), and a writer that
/// sends such bytes as they are (dds_writecdr), as a remote writer could.
#include <cstdint>
#include <cstring>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include <dds/dds.h>
#include <dds/ddsi/ddsi_cdrstream.h>
#include <dds/ddsi/ddsi_serdata.h>

#include "parallax/dds/entity.hpp"
#include "parallax/dds/wire.hpp"

namespace parallax::test {

/// Offsets in the XCDR2 payload of a RobotKeyframe (8-byte members aligned to 4): DHEADER 4,
/// robot_id 4, seq 8, stamp 8, intrinsics 84, pose.position 24, pose.orientation 32.
inline constexpr std::uint32_t kRobotKeyframePoseCov = 4 + 4 + 8 + 8 + 84 + 24 + 32;
inline constexpr std::uint32_t kRobotKeyframePoseEnd = kRobotKeyframePoseCov + 36 * 8;

/// The XCDR2 payload (no encapsulation header) Cyclone's serializer makes of a sample.
template <dds::WireType T>
std::vector<unsigned char> xcdr2(const T& msg) {
  dds_ostream_t os;
  dds_ostream_init(&os, 0, 2);
  const bool ok =
      dds_stream_write(&os, reinterpret_cast<const char*>(&msg), dds::TopicTraits<T>::descriptor()->m_ops) != nullptr;
  std::vector<unsigned char> out(os.m_buffer, os.m_buffer + os.m_index);
  dds_ostream_fini(&os);
  if (!ok) throw std::runtime_error("dds_stream_write failed");
  return out;
}

/// The first `len` bytes of an appendable topic's XCDR2 payload, its DHEADER set to match.
inline std::vector<unsigned char> cut_appendable(std::vector<unsigned char> payload, std::uint32_t len) {
  payload.resize(len);
  const std::uint32_t dheader = len - 4;
  std::memcpy(payload.data(), &dheader, 4);
  return payload;
}

/// Sends an XCDR2 payload of an appendable type (little-endian host) through `writer` as it
/// is. `type`: the sertype of the writer's topic (from any serdata of it, see sertype_of).
/// False if Cyclone's receive-side validation refused the bytes.
inline bool write_raw_xcdr2(dds_entity_t writer, const ddsi_sertype* type, const std::vector<unsigned char>& payload) {
  std::vector<unsigned char> wire = {0x00, 0x09, 0x00, 0x00};  // D_CDR2_LE, no padding
  wire.insert(wire.end(), payload.begin(), payload.end());
  ddsrt_iovec_t iov{wire.data(), static_cast<ddsrt_iov_len_t>(wire.size())};
  ddsi_serdata* sd = ddsi_serdata_from_ser_iov(type, SDK_DATA, 1, &iov, wire.size());
  if (sd == nullptr) return false;
  if (dds_writecdr(writer, sd) < 0) throw std::runtime_error("dds_writecdr failed");  // it took the reference
  return true;
}

struct SertypeUnref {
  void operator()(ddsi_sertype* t) const { ddsi_sertype_unref(t); }
};
using SertypeRef = std::unique_ptr<ddsi_sertype, SertypeUnref>;

/// The sertype of `reader`'s topic (Cyclone keeps one per type and domain), from the next
/// sample the reader holds (taken; waits up to 5 s).
template <dds::WireType T>
SertypeRef sertype_of(dds::Reader<T>& reader) {
  dds::ReadCondition rc(reader);
  dds::WaitSet ws;
  ws.attach(rc, dds::AttachToken{1});
  if (ws.wait(std::chrono::seconds(5)).empty()) throw std::runtime_error("no sample to take the sertype from");
  ddsi_serdata* sd = nullptr;
  dds_sample_info_t si;
  if (dds_takecdr(reader.handle(), &sd, 1, &si, DDS_ANY_STATE) != 1) throw std::runtime_error("dds_takecdr failed");
  SertypeRef type(ddsi_sertype_ref(sd->type));
  ddsi_serdata_unref(sd);
  return type;
}

}  // namespace parallax::test
