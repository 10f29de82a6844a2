#include "parallax/dds/qos.hpp"

#include <stdexcept>

namespace parallax::dds {

dds_duration_t to_dds(Duration d) {
  return d == Duration::max() ? DDS_INFINITY : static_cast<dds_duration_t>(d.count());
}

Qos::Qos() : q_(dds_create_qos()) {
  if (!q_) throw std::bad_alloc();
}
Qos::~Qos() {
  if (q_) dds_delete_qos(q_);
}
Qos::Qos(const Qos& o) : Qos() {
  dds_copy_qos(q_, o.q_);
}
Qos& Qos::operator=(const Qos& o) {
  if (this != &o) dds_copy_qos(q_, o.q_);
  return *this;
}
Qos::Qos(Qos&& o) noexcept : q_(o.q_) {
  o.q_ = nullptr;
}
Qos& Qos::operator=(Qos&& o) noexcept {
  if (this != &o) {
    if (q_) dds_delete_qos(q_);
    q_ = o.q_;
    o.q_ = nullptr;
  }
  return *this;
}

Qos Qos::reliable_keep_last(std::int32_t depth, Duration max_blocking) {
  Qos q;
  dds_qset_reliability(q.q_, DDS_RELIABILITY_RELIABLE, to_dds(max_blocking));
  dds_qset_durability(q.q_, DDS_DURABILITY_VOLATILE);
  dds_qset_history(q.q_, DDS_HISTORY_KEEP_LAST, depth);
  return q;
}

Qos Qos::reliable_keep_all(std::int32_t max_samples, std::int32_t max_instances, std::int32_t max_samples_per_instance,
                           Duration max_blocking) {
  Qos q;
  dds_qset_reliability(q.q_, DDS_RELIABILITY_RELIABLE, to_dds(max_blocking));
  dds_qset_durability(q.q_, DDS_DURABILITY_VOLATILE);
  dds_qset_history(q.q_, DDS_HISTORY_KEEP_ALL, DDS_LENGTH_UNLIMITED);
  dds_qset_resource_limits(q.q_, max_samples, max_instances, max_samples_per_instance);
  return q;
}

Qos Qos::transient_local(std::int32_t depth, Duration max_blocking) {
  Qos q;
  dds_qset_reliability(q.q_, DDS_RELIABILITY_RELIABLE, to_dds(max_blocking));
  dds_qset_durability(q.q_, DDS_DURABILITY_TRANSIENT_LOCAL);
  dds_qset_history(q.q_, DDS_HISTORY_KEEP_LAST, depth);
  // Cyclone serves late joiners from the durability-service history (default depth 1).
  dds_qset_durability_service(q.q_, 0, DDS_HISTORY_KEEP_LAST, depth, DDS_LENGTH_UNLIMITED, DDS_LENGTH_UNLIMITED,
                              DDS_LENGTH_UNLIMITED);
  return q;
}

Qos Qos::best_effort_status() {
  Qos q;
  dds_qset_reliability(q.q_, DDS_RELIABILITY_BEST_EFFORT, 0);
  dds_qset_durability(q.q_, DDS_DURABILITY_VOLATILE);
  dds_qset_history(q.q_, DDS_HISTORY_KEEP_LAST, 1);
  return q;
}

Qos& Qos::liveliness_automatic(Duration lease) {
  dds_qset_liveliness(q_, DDS_LIVELINESS_AUTOMATIC, to_dds(lease));
  return *this;
}
Qos& Qos::deadline(Duration period) {
  dds_qset_deadline(q_, to_dds(period));
  return *this;
}
Qos& Qos::history_keep_last(std::int32_t depth) {
  dds_qset_history(q_, DDS_HISTORY_KEEP_LAST, depth);
  return *this;
}
Qos& Qos::history_keep_all() {
  dds_qset_history(q_, DDS_HISTORY_KEEP_ALL, DDS_LENGTH_UNLIMITED);
  return *this;
}
Qos& Qos::resource_limits(std::int32_t max_samples, std::int32_t max_instances, std::int32_t max_samples_per_instance) {
  dds_qset_resource_limits(q_, max_samples, max_instances, max_samples_per_instance);
  return *this;
}
Qos& Qos::partition(const std::vector<std::string>& names) {
  std::vector<const char*> ps;
  ps.reserve(names.size());
  for (const auto& n : names) ps.push_back(n.c_str());
  dds_qset_partition(q_, static_cast<uint32_t>(ps.size()), ps.data());
  return *this;
}

}  // namespace parallax::dds
