#pragma once
/// Samples as bytes, for recording and replay (parallax record / replay): a reader that takes
/// each sample's CDR as received (with its 4-byte encapsulation header, Cyclone's native byte
/// order), and the way back, bytes → a sample written by an ordinary Writer<T>, through the
/// same checked deserialization as every Reader<T> (checked_read.hpp): bytes that are not a
/// whole sample of the type are refused with the reason, never written.
#include <array>
#include <string>
#include <vector>

#include "parallax/dds/checked_read.hpp"
#include "parallax/dds/entity.hpp"

namespace parallax::dds {

struct SerializedSample {
  std::vector<unsigned char> data;  ///< CDR with encapsulation header; empty when !info.valid_data
  SampleInfo info;
};

class SerializedReader {
 public:
  template <WireType T>
  SerializedReader(const Entity& parent, const Topic<T>& topic, const Qos& qos)
      : SerializedReader(parent.handle(), topic.handle(), topic.name(), qos) {}

  /// Appends up to `max` samples taken from the reader cache to `out`; returns how many.
  std::size_t take(std::vector<SerializedSample>& out, std::size_t max = 64);
  /// The GUID of the matched writer with this publication handle (16 bytes; cached), or
  /// empty when it is no longer known.
  std::vector<unsigned char> writer_guid(InstanceHandle publication);
  ReaderStatus status() const;
  dds_entity_t handle() const { return entity_.handle(); }
  const std::string& topic_name() const { return topic_; }

 private:
  SerializedReader(dds_entity_t parent, dds_entity_t topic, std::string name, const Qos& qos);
  std::unique_ptr<detail::EndpointState> state_;
  Entity entity_;
  std::string topic_;
  std::vector<ddsi_serdata*> sds_;
  std::vector<dds_sample_info_t> infos_;
  std::vector<std::pair<InstanceHandle, std::vector<unsigned char>>> guids_;
};

/// Writes the sample the bytes hold through `writer`; "" on success, else why the bytes were
/// refused (nothing written).
template <WireType T>
std::string write_serialized(Writer<T>& writer, const std::vector<unsigned char>& data,
                             std::vector<unsigned char>& scratch) {
  Owned<T> sample;
  std::string why =
      detail::read_serialized(data.data(), data.size(), TopicTraits<T>::descriptor(), sample.get(), scratch);
  if (why.empty()) writer.write(*sample);
  return why;
}

/// Decodes the bytes into an Owned<T> (for replay decisions that need a field, e.g. the robot
/// id of a landmark update); "" or why they were refused.
template <WireType T>
std::string decode_serialized(const std::vector<unsigned char>& data, Owned<T>& out,
                              std::vector<unsigned char>& scratch) {
  out.reset();
  return detail::read_serialized(data.data(), data.size(), TopicTraits<T>::descriptor(), out.get(), scratch);
}

}  // namespace parallax::dds
