#include "parallax/dds/serialized.hpp"

#include <cstring>

#include <dds/ddsi/ddsi_serdata.h>

#include "parallax/dds/error.hpp"

namespace parallax::dds {

SerializedReader::SerializedReader(dds_entity_t parent, dds_entity_t topic, std::string name, const Qos& qos)
    : state_(std::make_unique<detail::EndpointState>(StatusCallback{})),
      entity_(detail::create_reader(parent, topic, qos, state_.get())),
      topic_(std::move(name)) {}

std::size_t SerializedReader::take(std::vector<SerializedSample>& out, std::size_t max) {
  sds_.resize(max);
  const std::size_t n = detail::take_serdata(entity_.handle(), true, sds_, infos_, topic_);
  const detail::SerdataRefs refs{sds_, n};
  for (std::size_t i = 0; i < n; ++i) {
    SerializedSample s;
    s.info = to_sample_info(infos_[i]);
    if (s.info.valid_data) {
      const std::uint32_t size = ddsi_serdata_size(sds_[i]);
      s.data.resize(size);
      if (size > 0) ddsi_serdata_to_ser(sds_[i], 0, size, s.data.data());
    }
    out.push_back(std::move(s));
  }
  return n;
}

std::vector<unsigned char> SerializedReader::writer_guid(InstanceHandle publication) {
  for (const auto& [h, g] : guids_)
    if (h == publication) return g;
  dds_builtintopic_endpoint_t* ep = dds_get_matched_publication_data(entity_.handle(), publication.value());
  if (ep == nullptr) return {};
  std::vector<unsigned char> guid(ep->key.v, ep->key.v + sizeof ep->key.v);
  dds_builtintopic_free_endpoint(ep);
  guids_.emplace_back(publication, guid);
  return guid;
}

ReaderStatus SerializedReader::status() const {
  std::lock_guard lock(state_->mu);
  return state_->reader;
}

}  // namespace parallax::dds
