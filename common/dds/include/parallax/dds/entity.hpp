#pragma once
/// Thin RAII layer over the Cyclone DDS C API.
///
/// Ownership follows Cyclone's: deleting a participant deletes its children (publishers,
/// subscribers, topics, readers, writers); each wrapper deletes its own entity on
/// destruction (an already-deleted child is not an error). Declare the Participant first
/// so that it is destroyed last. WaitSets and GuardConditions belong to the library
/// (DDS_CYCLONEDDS_HANDLE), so they can wait on entities of any participant.
///
///   Participant p(domain);                       // applies configure_environment()
///   Topic<parallax_RobotKeyframe> t(p, kRobotKeyframeTopic);
///   Publisher pub(p, {robot_partition(7)});      // partitions address one robot
///   Writer<parallax_RobotKeyframe> w(pub, t, Qos::reliable_keep_last(8));
///   w.write(*to_msg(keyframe));                  // counts CDR bytes (bytes_written())
///   Reader<parallax_RobotKeyframe> r(p, t, Qos::reliable_keep_last(8));
///   for (auto& s : r.take()) if (s.info.valid_data) from_msg(*s.data) ...
///
/// Status: every Writer/Reader has a listener that keeps counters (WriterStatus /
/// ReaderStatus: matched peers, liveliness, deadlines, lost samples) and forwards each
/// event to an optional callback (called on a Cyclone thread: keep it short, no DDS calls
/// that block on the same entity).
///
/// Users of this layer (the agents) see none of Cyclone's types: instance and publication
/// handles are InstanceHandle, wait-set tokens AttachToken, and the waits return a status
/// (AckStatus, bool for matches) instead of a return code.
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <functional>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include <dds/dds.h>

#include "parallax/dds/checked_read.hpp"
#include "parallax/dds/error.hpp"
#include "parallax/dds/qos.hpp"
#include "parallax/dds/wire.hpp"

namespace parallax::dds {

/// A Cyclone instance handle: an instance of a keyed topic, or a matched writer (publication
/// handle) or reader (subscription handle). Only compared, ordered and stored by users; 0
/// (default-constructed) is none.
class InstanceHandle {
 public:
  constexpr InstanceHandle() = default;
  constexpr explicit InstanceHandle(std::uint64_t value) : value_(value) {}
  constexpr std::uint64_t value() const { return value_; }
  constexpr explicit operator bool() const { return value_ != 0; }
  friend constexpr auto operator<=>(InstanceHandle, InstanceHandle) = default;

 private:
  std::uint64_t value_ = 0;
};

/// What a WaitSet reports for a triggered condition: the token it was attached with.
class AttachToken {
 public:
  constexpr explicit AttachToken(std::intptr_t value) : value_(value) {}
  constexpr std::intptr_t value() const { return value_; }
  friend constexpr bool operator==(AttachToken, AttachToken) = default;

 private:
  std::intptr_t value_;
};

/// The outcome of Writer::wait_for_acks().
enum class AckStatus {
  kAcknowledged,  ///< every matched reliable reader acknowledged every sample written so far
  kTimedOut,      ///< some did not within the timeout
};
const char* to_string(AckStatus s);

/// Owns one dds_entity_t (deleted on destruction). Move-only.
class Entity {
 public:
  Entity() = default;
  explicit Entity(dds_entity_t handle) : h_(handle) {}
  ~Entity();
  Entity(const Entity&) = delete;
  Entity& operator=(const Entity&) = delete;
  Entity(Entity&& o) noexcept : h_(o.h_) { o.h_ = 0; }
  Entity& operator=(Entity&& o) noexcept;
  dds_entity_t handle() const { return h_; }

 private:
  dds_entity_t h_ = 0;
};

class Participant : public Entity {
 public:
  /// Calls configure_environment() first. Throws parallax::ConfigError naming the
  /// configuration file when Cyclone cannot create the participant (invalid XML, unknown
  /// element, no such interface, domain id without free ports...).
  explicit Participant(dds_domainid_t domain, const Qos* qos = nullptr);
  dds_domainid_t domain_id() const { return domain_; }
  /// Participants on this domain other than this one that discovery has found within `wait`
  /// (the DCPSParticipant built-in topic): how a launcher tells a domain in use.
  std::size_t count_other_participants(std::chrono::milliseconds wait) const;

 private:
  dds_domainid_t domain_;
};

/// A publisher; `partitions` empty = the default partition. The initializer addresses
/// landmark updates to robot k through a publisher in robot_partition(k).
class Publisher : public Entity {
 public:
  explicit Publisher(const Participant& p, const std::vector<std::string>& partitions = {});
};

class Subscriber : public Entity {
 public:
  explicit Subscriber(const Participant& p, const std::vector<std::string>& partitions = {});
};

template <WireType T>
class Topic : public Entity {
 public:
  Topic(const Participant& p, const std::string& name, const Qos* qos = nullptr)
      : Entity(check(dds_create_topic(p.handle(), TopicTraits<T>::descriptor(), name.c_str(),
                                      qos ? qos->get() : nullptr, nullptr),
                     "dds_create_topic(" + name + ")")),
        name_(name) {}
  const std::string& name() const { return name_; }

 private:
  std::string name_;
};

enum class StatusKind {
  kPublicationMatched,   ///< writer: a reader matched (change > 0) or went away (< 0)
  kSubscriptionMatched,  ///< reader: a writer matched or went away
  kLivelinessChanged,    ///< reader: a matched writer became alive (change > 0) or not alive
  kLivelinessLost,       ///< writer: it failed to assert liveliness in time
  kDeadlineMissed,       ///< reader (requested) or writer (offered) deadline missed
  kSampleLost,           ///< reader: a sample was lost (best-effort gap)
};
const char* to_string(StatusKind k);

struct StatusEvent {
  StatusKind kind;
  InstanceHandle handle;     ///< publication/subscription (matched, liveliness) or instance (deadline)
  std::int32_t current = 0;  ///< current matched / alive count where meaningful
  std::int32_t change = 0;   ///< change of that count
};
using StatusCallback = std::function<void(const StatusEvent&)>;

struct WriterStatus {
  std::int32_t matched_readers = 0;  ///< currently matched
  std::uint32_t matched_total = 0;   ///< ever matched
  std::uint32_t liveliness_lost = 0;
  std::uint32_t deadline_missed = 0;  ///< offered deadline missed
};

struct ReaderStatus {
  std::int32_t matched_writers = 0;
  std::uint32_t matched_total = 0;
  std::int32_t alive_writers = 0;      ///< liveliness: writers currently alive
  std::int32_t not_alive_writers = 0;  ///< writers whose lease expired (process gone or hung)
  std::uint32_t liveliness_changes = 0;
  std::uint32_t deadline_missed = 0;  ///< requested deadline missed (sum over instances)
  std::uint32_t samples_lost = 0;
};

namespace detail {

/// Counters + callback behind a writer's or reader's listener (stable address).
struct EndpointState {
  explicit EndpointState(StatusCallback cb) : callback(std::move(cb)) {}
  mutable std::mutex mu;
  std::condition_variable cv;
  WriterStatus writer;
  ReaderStatus reader;
  StatusCallback callback;
  void notify(const StatusEvent& e);
};

/// A listener for the writer (or reader) statuses, bound to `state`; caller deletes it.
dds_listener_t* make_writer_listener(EndpointState* state);
dds_listener_t* make_reader_listener(EndpointState* state);

/// CDR size (bytes, including the 4-byte encapsulation header) of a sample, computed with
/// Cyclone's own serializer (dds_stream_write) on the descriptor's ops, in the XCDR
/// version Cyclone picks for the type; the stream buffer is reused between calls.
class CdrSizer {
 public:
  explicit CdrSizer(const dds_topic_descriptor_t* desc);
  ~CdrSizer();
  CdrSizer(const CdrSizer&) = delete;
  CdrSizer& operator=(const CdrSizer&) = delete;
  std::uint32_t size(const void* sample);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

dds_entity_t create_writer(dds_entity_t parent, dds_entity_t topic, const Qos& qos, EndpointState* state);
dds_entity_t create_reader(dds_entity_t parent, dds_entity_t topic, const Qos& qos, EndpointState* state);
bool wait_matched(const EndpointState& s, bool writer, int n, Duration timeout);
InstanceHandle instance_handle_of(dds_entity_t entity);

}  // namespace detail

template <WireType T>
class Writer {
 public:
  /// `parent`: a Publisher (partitions) or the Participant (default partition).
  Writer(const Entity& parent, const Topic<T>& topic, const Qos& qos, StatusCallback cb = {})
      : state_(std::make_unique<detail::EndpointState>(std::move(cb))),
        sizer_(std::make_unique<detail::CdrSizer>(TopicTraits<T>::descriptor())),
        entity_(detail::create_writer(parent.handle(), topic.handle(), qos, state_.get())),
        topic_(topic.name()) {}

  /// Writes one sample (blocks at most the QoS max_blocking when reliable and full).
  void write(const T& sample) {
    const std::uint32_t bytes = count_bytes_ ? sizer_->size(&sample) : 0;
    if (const dds_return_t rc = dds_write(entity_.handle(), &sample); rc < 0)
      check(rc, "dds_write(" + topic_ + ")");  // context string built on failure only
    samples_.fetch_add(1, std::memory_order_relaxed);
    bytes_.fetch_add(bytes, std::memory_order_relaxed);
  }
  void write(const Owned<T>& sample) { write(*sample); }

  /// Tells readers this writer no longer updates the instance (key fields of `sample`).
  void unregister_instance(const T& sample) {
    check(dds_unregister_instance(entity_.handle(), &sample), "dds_unregister_instance(" + topic_ + ")");
  }

  /// Waits until every matched reliable reader acknowledged everything written so far (call
  /// before a publisher process exits, or to pace a writer by its readers). A timeout is a
  /// status, any other failure a DdsError.
  [[nodiscard]] AckStatus wait_for_acks(Duration timeout) {
    const dds_return_t rc = dds_wait_for_acks(entity_.handle(), to_dds(timeout));
    if (rc == DDS_RETCODE_TIMEOUT) return AckStatus::kTimedOut;
    check(rc, "dds_wait_for_acks(" + topic_ + ")");
    return AckStatus::kAcknowledged;
  }

  /// This writer's publication handle: what readers see as SampleInfo::publication_handle
  /// (and StatusEvent::handle) for its samples.
  InstanceHandle publication_handle() const { return detail::instance_handle_of(entity_.handle()); }

  std::uint64_t samples_written() const { return samples_.load(std::memory_order_relaxed); }
  /// Sum of the CDR sizes of the samples written (see CdrSizer); 0 if counting is off.
  std::uint64_t bytes_written() const { return bytes_.load(std::memory_order_relaxed); }
  /// Byte counting costs one extra serialization pass per write (measured in bench/dds).
  void set_count_bytes(bool on) { count_bytes_ = on; }

  WriterStatus status() const {
    std::lock_guard lock(state_->mu);
    return state_->writer;
  }
  /// Waits until at least n readers are matched; false on timeout.
  bool wait_for_readers(int n, Duration timeout) const { return detail::wait_matched(*state_, true, n, timeout); }

  dds_entity_t handle() const { return entity_.handle(); }
  const std::string& topic_name() const { return topic_; }

 private:
  std::unique_ptr<detail::EndpointState> state_;  // outlives entity_ (declared first)
  std::unique_ptr<detail::CdrSizer> sizer_;
  Entity entity_;
  std::string topic_;
  bool count_bytes_ = true;
  std::atomic<std::uint64_t> samples_{0};
  std::atomic<std::uint64_t> bytes_{0};
};

enum class InstanceState { kAlive, kDisposed, kNoWriters };

struct SampleInfo {
  bool valid_data = false;  ///< false: only the key fields are set (dispose / unregister)
  InstanceState instance_state = InstanceState::kAlive;
  InstanceHandle instance_handle;
  InstanceHandle publication_handle;  ///< the writer that wrote it
  dds_time_t source_timestamp = 0;
  dds_time_t reception_timestamp = 0;
};
SampleInfo to_sample_info(const dds_sample_info_t& si);

/// A sample deserialized into memory this process owns, with its SampleInfo.
template <WireType T>
struct Sample {
  Owned<T> data;
  SampleInfo info;
  /// Empty, or why the received message could not be deserialized (then `data` is not to be
  /// used; see checked_read.hpp). Count and log it like a from_msg() rejection.
  std::string rejected;
};

namespace detail {
/// dds_takecdr / dds_readcdr; throws DdsError naming the topic on failure.
std::size_t take_serdata(dds_entity_t reader, bool take, std::vector<ddsi_serdata*>& sds,
                         std::vector<dds_sample_info_t>& infos, const std::string& topic);
/// Releases the serdata references taken (also when a deserialization threw).
struct SerdataRefs {
  std::vector<ddsi_serdata*>& sds;
  std::size_t n;
  ~SerdataRefs();
};
}  // namespace detail

template <WireType T>
class Reader {
 public:
  /// `parent`: a Subscriber (partitions) or the Participant (default partition).
  Reader(const Entity& parent, const Topic<T>& topic, const Qos& qos, StatusCallback cb = {})
      : state_(std::make_unique<detail::EndpointState>(std::move(cb))),
        entity_(detail::create_reader(parent.handle(), topic.handle(), qos, state_.get())),
        topic_(topic.name()) {}

  /// Removes up to max samples from the reader cache, deserialized into Owned<T> buffers
  /// (no loan is kept) through detail::read_serdata: a message that is not a whole sample
  /// comes back with Sample::rejected set.
  std::vector<Sample<T>> take(std::size_t max = 64) { return fetch(max, true); }
  /// Same, leaving the samples in the cache (marked read).
  std::vector<Sample<T>> read(std::size_t max = 64) { return fetch(max, false); }

  /// Hot path without allocation: takes up to buf.size() samples into the caller's samples,
  /// whose sequence buffers are reused when large enough (as Cyclone's own loans do).
  /// Returns the number taken: buf[0..n) are valid, the rest keep their old contents.
  std::size_t take_into(std::vector<Sample<T>>& buf) {
    std::lock_guard lock(mu_);
    sds_.resize(buf.size());
    const std::size_t n = detail::take_serdata(entity_.handle(), true, sds_, infos_, topic_);
    const detail::SerdataRefs refs{sds_, n};
    for (std::size_t i = 0; i < n; ++i) deserialize(i, buf[i]);
    return n;
  }

  ReaderStatus status() const {
    std::lock_guard lock(state_->mu);
    return state_->reader;
  }
  /// Waits until at least n writers are matched; false on timeout.
  bool wait_for_writers(int n, Duration timeout) const { return detail::wait_matched(*state_, false, n, timeout); }

  dds_entity_t handle() const { return entity_.handle(); }
  const std::string& topic_name() const { return topic_; }

 private:
  std::vector<Sample<T>> fetch(std::size_t max, bool take) {
    std::lock_guard lock(mu_);
    sds_.resize(max);
    const std::size_t n = detail::take_serdata(entity_.handle(), take, sds_, infos_, topic_);
    const detail::SerdataRefs refs{sds_, n};
    std::vector<Sample<T>> out(n);
    for (std::size_t i = 0; i < n; ++i) deserialize(i, out[i]);
    return out;
  }

  void deserialize(std::size_t i, Sample<T>& s) {
    s.info = to_sample_info(infos_[i]);
    s.rejected = detail::read_serdata(sds_[i], s.info.valid_data, TopicTraits<T>::descriptor(), s.data.get(), scratch_);
  }

  std::unique_ptr<detail::EndpointState> state_;
  Entity entity_;
  std::string topic_;
  std::mutex mu_;  // take/read may be called from several threads
  std::vector<ddsi_serdata*> sds_;
  std::vector<dds_sample_info_t> infos_;
  std::vector<unsigned char> scratch_;
};

/// Triggered while the reader holds samples in the given states (default: any).
class ReadCondition : public Entity {
 public:
  template <WireType T>
  explicit ReadCondition(const Reader<T>& r, uint32_t mask = DDS_ANY_STATE) : ReadCondition(r.handle(), mask) {}
  /// On any reader entity (a SerializedReader's handle()).
  explicit ReadCondition(dds_entity_t reader, uint32_t mask = DDS_ANY_STATE)
      : Entity(check(dds_create_readcondition(reader, mask), "dds_create_readcondition")) {}
};

class GuardCondition : public Entity {
 public:
  GuardCondition();
  void trigger();
  void reset();
  bool triggered() const;
};

class WaitSet : public Entity {
 public:
  WaitSet();
  /// Attaches a condition (or entity); wait() reports `token` when it triggers.
  void attach(const Entity& condition, AttachToken token);
  void detach(const Entity& condition);
  /// Blocks until at least one attached condition triggers or the timeout passes; returns
  /// the tokens of the triggered conditions (empty on timeout).
  std::vector<AttachToken> wait(Duration timeout);

 private:
  std::vector<dds_attach_t> buf_ = std::vector<dds_attach_t>(64);
};

/// Clean shutdown on SIGINT/SIGTERM: the handler (async-signal-safe) writes to a pipe; a
/// watcher thread triggers guard(), which wakes any WaitSet it is attached to. At most one
/// instance per process at a time; the previous handlers are restored on destruction.
class ShutdownSignal {
 public:
  ShutdownSignal();
  ~ShutdownSignal();
  ShutdownSignal(const ShutdownSignal&) = delete;
  ShutdownSignal& operator=(const ShutdownSignal&) = delete;

  const GuardCondition& guard() const { return guard_; }
  bool requested() const { return requested_.load(); }
  /// The signal that was received (0 if none, or if request() was called).
  int signal_number() const { return signo_.load(); }
  /// Requests shutdown programmatically (same effect as a signal).
  void request();

 private:
  void watch();
  GuardCondition guard_;
  int pipe_[2] = {-1, -1};
  std::atomic<bool> requested_{false};
  std::atomic<int> signo_{0};
  std::thread watcher_;
};

}  // namespace parallax::dds
