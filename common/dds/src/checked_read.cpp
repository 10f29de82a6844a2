#include "parallax/dds/checked_read.hpp"

#include <cstring>

#include <dds/dds.h>
#include <dds/ddsi/ddsi_cdrstream.h>
#include <dds/ddsi/ddsi_serdata.h>
#include <dds/ddsi/ddsi_sertype.h>
#include <dds/ddsrt/endian.h>

namespace parallax::dds::detail {
namespace {

constexpr std::uint32_t kHeader = 4;  // CDR encapsulation: identifier (2), options (2)

// scratch[0, size) holds the payload, followed by zeros: at least `size` + 8 of them, more
// than the over-read Cyclone 0.10.2 lets through (at most half of one 8-byte array, or 4
// bytes of one 8-byte member: see the header).
std::string read_in_place(std::vector<unsigned char>& scratch, std::uint32_t size, std::uint32_t xcdr,
                          const std::uint32_t* ops, void* sample) {
  // Where the sample ends by the type (for an appendable type, its DHEADER), as Cyclone's
  // own validation sees it; the data is already in native byte order.
  std::uint32_t end = 0;
  if (dds_stream_normalize_data(reinterpret_cast<char*>(scratch.data()), &end, size, false, xcdr, ops) == nullptr)
    return "malformed CDR: the " + std::to_string(size) + "-byte payload fails the type's validation";
  dds_istream_t is;
  dds_istream_init(&is, end, scratch.data(), xcdr);
  dds_stream_read(&is, static_cast<char*>(sample), ops);
  const std::uint32_t used = is.m_index;
  dds_istream_fini(&is);
  if (used > end)
    return "truncated sample: its members need " + std::to_string(used) + " bytes, the message holds " +
           std::to_string(end);
  return {};
}

// The key fields of a sample without data (dispose, unregister) from the key Cyclone keeps
// for the instance: its XCDR2 key serialization, native byte order. Cyclone's own reader
// needs the reader's sertype here, which 0.10.2 does not expose; every key of our topics is
// one 4-byte integer member, and anything else is refused.
std::string read_key(const ddsi_serdata* sd, const dds_topic_descriptor_t* desc, void* sample) {
  const std::uint32_t size = ddsi_serdata_size(sd);
  if (size < kHeader) return "malformed key";
  std::vector<unsigned char> key(size);
  ddsi_serdata_to_ser(sd, 0, size, key.data());
  std::uint32_t pos = kHeader;
  for (std::uint32_t k = 0; k < desc->m_nkeys; ++k) {
    const std::uint32_t* kof = desc->m_ops + desc->m_keys[k].m_offset;
    if (DDS_OP(kof[0]) != DDS_OP_KOF || (kof[0] & 0xffffu) != 1) return "unsupported key (a nested key member)";
    const std::uint32_t* adr = desc->m_ops + kof[1];
    if (DDS_OP_TYPE(adr[0]) != DDS_OP_VAL_4BY) return "unsupported key (not a 4-byte member)";
    if (pos + 4 > size) return "malformed key: " + std::to_string(size - kHeader) + " bytes";
    std::memcpy(static_cast<char*>(sample) + adr[1], key.data() + pos, 4);
    pos += 4;
  }
  return {};
}

// Makes scratch `size` bytes for the payload (left as they are: the caller writes them)
// followed by `size` + 8 zero bytes; the buffer's capacity is kept between samples.
unsigned char* prepare(std::vector<unsigned char>& scratch, std::uint32_t size) {
  const std::size_t total = 2 * std::size_t{size} + 8;
  if (scratch.size() < total) scratch.resize(total);
  std::memset(scratch.data() + size, 0, total - size);
  return scratch.data();
}

}  // namespace

std::string read_cdr(const unsigned char* payload, std::uint32_t size, std::uint32_t xcdr, const std::uint32_t* ops,
                     void* sample, std::vector<unsigned char>& scratch) {
  unsigned char* buf = prepare(scratch, size);
  if (size > 0) std::memcpy(buf, payload, size);
  return read_in_place(scratch, size, xcdr, ops, sample);
}

std::string read_serdata(const ddsi_serdata* sd, bool valid_data, const dds_topic_descriptor_t* desc, void* sample,
                         std::vector<unsigned char>& scratch) {
  if (!valid_data) return read_key(sd, desc, sample);
  const std::uint32_t* ops = desc->m_ops;
  const std::uint32_t total = ddsi_serdata_size(sd);
  if (total < kHeader) return "malformed CDR: " + std::to_string(total) + "-byte message without a header";
  unsigned char header[kHeader];
  ddsi_serdata_to_ser(sd, 0, kHeader, header);
  std::uint16_t identifier = 0;
  std::memcpy(&identifier, header, 2);  // as stored: Cyclone's byte order for the macros
  const std::uint32_t xcdr = ddsi_sertype_enc_id_xcdr_version(identifier);
  if (xcdr != 1 && xcdr != 2) return "malformed CDR: unknown encoding " + std::to_string(identifier);
  const std::uint32_t pad = header[3] & 3u;  // options, big-endian: padding at the end
  const std::uint32_t size = total - kHeader;
  if (pad > size) return "malformed CDR: more padding than payload";
  unsigned char* buf = prepare(scratch, size);
  if (size > 0) ddsi_serdata_to_ser(sd, kHeader, size, buf);
  std::memset(scratch.data() + (size - pad), 0, pad);
  return read_in_place(scratch, size - pad, xcdr, ops, sample);
}

std::string read_serialized(const unsigned char* data, std::size_t total_size, const dds_topic_descriptor_t* desc,
                            void* sample, std::vector<unsigned char>& scratch) {
  if (total_size < kHeader || total_size > UINT32_MAX)
    return "malformed CDR: " + std::to_string(total_size) + "-byte message without a header";
  std::uint16_t identifier = 0;
  std::memcpy(&identifier, data, 2);
  const std::uint32_t xcdr = ddsi_sertype_enc_id_xcdr_version(identifier);
  if (xcdr != 1 && xcdr != 2) return "malformed CDR: unknown encoding " + std::to_string(identifier);
  // The identifier's last bit: 1 little-endian (CDR_LE, CDR2_LE, D_CDR2_LE, ...).
  const bool little = (data[1] & 1u) != 0;
  const bool bswap = little != (DDSRT_ENDIAN == DDSRT_LITTLE_ENDIAN);
  const std::uint32_t pad = data[3] & 3u;
  const auto size = static_cast<std::uint32_t>(total_size - kHeader);
  if (pad > size) return "malformed CDR: more padding than payload";
  unsigned char* buf = prepare(scratch, size);
  if (size > 0) std::memcpy(buf, data + kHeader, size);
  std::memset(scratch.data() + (size - pad), 0, pad);
  if (bswap) {
    // Into native byte order (validating on the way), then read as received data is.
    std::uint32_t end = 0;
    if (dds_stream_normalize_data(reinterpret_cast<char*>(scratch.data()), &end, size - pad, true, xcdr, desc->m_ops) ==
        nullptr)
      return "malformed CDR: the " + std::to_string(size - pad) + "-byte payload fails the type's validation";
  }
  return read_in_place(scratch, size - pad, xcdr, desc->m_ops, sample);
}

}  // namespace parallax::dds::detail
