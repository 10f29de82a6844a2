#pragma once
/// QoS: an owning wrapper over dds_qos_t with named profiles and setters.
///
/// Profiles (all return a fresh Qos; chain setters to refine):
///  * reliable_keep_last(n): RELIABLE, VOLATILE, KEEP_LAST n per instance. Writers block at
///    most `max_blocking` when a reader's cache is full. Use: streams where only the newest
///    samples matter while both ends live (robot keyframes: a keyframe the initializer
///    could not process in time is superseded by the next one).
///  * reliable_keep_all(max_samples, max_instances, max_per_instance): RELIABLE, VOLATILE,
///    KEEP_ALL bounded by RESOURCE_LIMITS; a full reader cache makes the writer block
///    (up to max_blocking) instead of dropping. Use: landmark updates (none may be lost
///    while both ends live).
///  * transient_local(n): RELIABLE, TRANSIENT_LOCAL, KEEP_LAST n: the writer keeps its last
///    n samples per instance and hands them to readers that join later. Use: human
///    keyframes (a restarted initializer gets the recent human views at once) and agent
///    status (a late launcher/initializer learns every agent).
///  * best_effort_status(): BEST_EFFORT, VOLATILE, KEEP_LAST 1: periodic telemetry whose
///    loss is harmless (progress counters).
/// Setters: liveliness_automatic(lease) — the writer's participant asserts liveliness
/// automatically; a reader sees the writer as not alive `lease` after its process dies or
/// hangs (Reader::status().liveliness_*). deadline(period) — a reader expects a sample per
/// instance at least every `period` (Reader::status().deadline_missed).
/// Partitions are publisher/subscriber QoS: see Publisher/Subscriber in entity.hpp.
#include <chrono>
#include <cstdint>
#include <string>
#include <vector>

#include <dds/dds.h>

namespace parallax::dds {

using Duration = std::chrono::nanoseconds;

/// dds_duration_t of a std::chrono duration (DDS_INFINITY for Duration::max()).
dds_duration_t to_dds(Duration d);

class Qos {
 public:
  Qos();
  ~Qos();
  Qos(const Qos& other);
  Qos& operator=(const Qos& other);
  Qos(Qos&& other) noexcept;
  Qos& operator=(Qos&& other) noexcept;

  static Qos reliable_keep_last(std::int32_t depth, Duration max_blocking = std::chrono::seconds(1));
  static Qos reliable_keep_all(std::int32_t max_samples, std::int32_t max_instances,
                               std::int32_t max_samples_per_instance, Duration max_blocking = std::chrono::seconds(1));
  static Qos transient_local(std::int32_t depth, Duration max_blocking = std::chrono::seconds(1));
  static Qos best_effort_status();

  Qos& liveliness_automatic(Duration lease);
  Qos& deadline(Duration period);
  Qos& history_keep_last(std::int32_t depth);
  Qos& history_keep_all();
  Qos& resource_limits(std::int32_t max_samples, std::int32_t max_instances, std::int32_t max_samples_per_instance);
  Qos& partition(const std::vector<std::string>& names);

  const dds_qos_t* get() const { return q_; }
  dds_qos_t* get() { return q_; }

 private:
  dds_qos_t* q_;
};

}  // namespace parallax::dds
