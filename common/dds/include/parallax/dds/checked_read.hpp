#pragma once
/// Deserialization of received samples that cannot read past the message.
///
/// Cyclone DDS 0.10.2 validates every received sample (dds_stream_normalize) before a
/// reader deserializes it (dds_stream_read), but in XCDR2 — what Cyclone uses for our
/// @appendable topics — its bounds check of an 8-byte primitive (double, long long) and of
/// an array of them uses the XCDR2 alignment (4) as the element size: only half of a
/// double array is checked to be in the message. A message cut inside such an array passes,
/// and dds_take then reads up to that half beyond the received buffer (heap over-read,
/// found by fuzz/fuzz_dds_convert.cpp; fixed in later Cyclone releases, which check the
/// size and the alignment separately).
///
/// Reader<T> therefore takes the serialized samples (dds_takecdr) and deserializes them
/// here: the payload is copied into a buffer followed by as many zero bytes as it is long
/// (more than the largest over-read the check lets through), Cyclone's own dds_stream_read
/// turns it into the sample, and a sample whose members needed more bytes than the message
/// holds is refused with the reason. Nothing is read outside memory this process owns.
#include <cstdint>
#include <string>
#include <vector>

struct ddsi_serdata;
struct dds_topic_descriptor;
typedef struct dds_topic_descriptor dds_topic_descriptor_t;

namespace parallax::dds::detail {

/// Deserializes one normalized (native byte order) CDR payload, without the 4-byte
/// encapsulation header, of XCDR version `xcdr` (1 or 2) into `sample` (zeroed or holding
/// an earlier sample of the type: its sequences are reused). Returns "" on success, or why
/// the payload was refused (then `sample` holds what was read, zero-filled past the end).
/// `scratch` is a reusable buffer.
std::string read_cdr(const unsigned char* payload, std::uint32_t size, std::uint32_t xcdr, const std::uint32_t* ops,
                     void* sample, std::vector<unsigned char>& scratch);

/// Deserializes a sample Cyclone received (from dds_takecdr / dds_readcdr) of the topic type
/// `desc`: the key fields only when `valid_data` is false (dispose, unregister; keys of one
/// 4-byte member each, as all of ours), else the whole sample through read_cdr. Returns ""
/// or the reason the sample was refused.
std::string read_serdata(const ddsi_serdata* sd, bool valid_data, const dds_topic_descriptor_t* desc, void* sample,
                         std::vector<unsigned char>& scratch);

/// Deserializes CDR bytes as a recording keeps them (4-byte encapsulation header first, then
/// the payload, in either byte order) of the type `desc` into `sample`: "" or the reason
/// they were refused (serialized.hpp, parallax replay).
std::string read_serialized(const unsigned char* data, std::size_t size, const dds_topic_descriptor_t* desc,
                            void* sample, std::vector<unsigned char>& scratch);

}  // namespace parallax::dds::detail
