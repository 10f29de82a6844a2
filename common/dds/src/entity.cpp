#include "parallax/dds/entity.hpp"

#include <fcntl.h>
#include <signal.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <stdexcept>

#include <dds/ddsi/ddsi_cdrstream.h>
#include <dds/ddsi/ddsi_serdata.h>

#include "parallax/base/errors.hpp"
#include "parallax/base/log.hpp"
#include "parallax/dds/config.hpp"

namespace parallax::dds {

// ---------------------------------------------------------------------------------------
// Entities
// ---------------------------------------------------------------------------------------
Entity::~Entity() {
  // Deleting a parent deletes its children: a child deleted that way reports
  // ALREADY_DELETED / BAD_PARAMETER here, which is expected and ignored.
  if (h_ > 0) (void)dds_delete(h_);
}

Entity& Entity::operator=(Entity&& o) noexcept {
  if (this != &o) {
    if (h_ > 0) (void)dds_delete(h_);
    h_ = o.h_;
    o.h_ = 0;
  }
  return *this;
}

namespace {
dds_entity_t create_participant(dds_domainid_t domain, const Qos* qos) {
  const std::string uri = configure_environment();
  try {
    return check(dds_create_participant(domain, qos ? qos->get() : nullptr, nullptr),
                 "dds_create_participant(domain " + std::to_string(domain) + ")");
  } catch (const DdsError& e) {
    const auto files = config_files_in_uri(uri);
    std::string name = files.empty() ? "CYCLONEDDS_URI" : files.front();
    for (std::size_t i = 1; i < files.size(); ++i) name += "," + files[i];
    throw ConfigError(name, std::string("Cyclone DDS rejected this configuration or domain id (") + e.what() +
                                "); Cyclone's own message above names the offending element");
  }
}

Qos partition_qos(const std::vector<std::string>& partitions) {
  Qos q;
  q.partition(partitions);
  return q;
}
}  // namespace

Participant::Participant(dds_domainid_t domain, const Qos* qos)
    : Entity(create_participant(domain, qos)), domain_(domain) {}

std::size_t Participant::count_other_participants(std::chrono::milliseconds wait) const {
  const Entity reader(check(dds_create_reader(handle(), DDS_BUILTIN_TOPIC_DCPSPARTICIPANT, nullptr, nullptr),
                            "dds_create_reader(DCPSParticipant)"));
  dds_guid_t own;
  check(dds_get_guid(handle(), &own), "dds_get_guid");
  std::this_thread::sleep_for(wait);
  std::size_t others = 0;
  constexpr std::size_t kBatch = 64;
  void* buf[kBatch] = {};
  dds_sample_info_t info[kBatch];
  while (true) {
    const dds_return_t n = dds_take(reader.handle(), buf, info, kBatch, kBatch);
    check(n, "dds_take(DCPSParticipant)");
    if (n == 0) break;
    for (dds_return_t i = 0; i < n; ++i) {
      const auto* p = static_cast<const dds_builtintopic_participant_t*>(buf[i]);
      if (info[i].valid_data && info[i].instance_state == DDS_IST_ALIVE &&
          std::memcmp(p->key.v, own.v, sizeof own.v) != 0)
        ++others;
    }
    dds_return_loan(reader.handle(), buf, n);
  }
  return others;
}

Publisher::Publisher(const Participant& p, const std::vector<std::string>& partitions)
    : Entity(check(
          dds_create_publisher(p.handle(), partitions.empty() ? nullptr : partition_qos(partitions).get(), nullptr),
          "dds_create_publisher")) {}

Subscriber::Subscriber(const Participant& p, const std::vector<std::string>& partitions)
    : Entity(check(
          dds_create_subscriber(p.handle(), partitions.empty() ? nullptr : partition_qos(partitions).get(), nullptr),
          "dds_create_subscriber")) {}

static_assert(sizeof(dds_instance_handle_t) == sizeof(std::uint64_t) && sizeof(dds_attach_t) == sizeof(std::intptr_t));

const char* to_string(AckStatus s) {
  switch (s) {
    case AckStatus::kAcknowledged: return "acknowledged";
    case AckStatus::kTimedOut: return "timed out";
  }
  return "unknown";
}

const char* to_string(StatusKind k) {
  switch (k) {
    case StatusKind::kPublicationMatched: return "publication_matched";
    case StatusKind::kSubscriptionMatched: return "subscription_matched";
    case StatusKind::kLivelinessChanged: return "liveliness_changed";
    case StatusKind::kLivelinessLost: return "liveliness_lost";
    case StatusKind::kDeadlineMissed: return "deadline_missed";
    case StatusKind::kSampleLost: return "sample_lost";
  }
  return "unknown";
}

SampleInfo to_sample_info(const dds_sample_info_t& si) {
  SampleInfo out;
  out.valid_data = si.valid_data;
  out.instance_state = si.instance_state == DDS_IST_ALIVE                ? InstanceState::kAlive
                       : si.instance_state == DDS_IST_NOT_ALIVE_DISPOSED ? InstanceState::kDisposed
                                                                         : InstanceState::kNoWriters;
  out.instance_handle = InstanceHandle(si.instance_handle);
  out.publication_handle = InstanceHandle(si.publication_handle);
  out.source_timestamp = si.source_timestamp;
  out.reception_timestamp = 0;  // not exposed by Cyclone 0.10's dds_sample_info_t
  return out;
}

// ---------------------------------------------------------------------------------------
// Listeners → counters and callbacks
// ---------------------------------------------------------------------------------------
namespace detail {

void EndpointState::notify(const StatusEvent& e) {
  cv.notify_all();
  if (callback) {
    try {
      callback(e);
    } catch (const std::exception& ex) {
      // A listener runs on a Cyclone thread: an exception must not escape into C.
      log().error("DDS status callback ({}) threw: {}", to_string(e.kind), ex.what());
    }
  }
}

namespace {
EndpointState* st(void* arg) {
  return static_cast<EndpointState*>(arg);
}

void on_publication_matched(dds_entity_t, const dds_publication_matched_status_t s, void* arg) {
  {
    std::lock_guard lock(st(arg)->mu);
    st(arg)->writer.matched_readers = static_cast<int32_t>(s.current_count);
    st(arg)->writer.matched_total = s.total_count;
  }
  st(arg)->notify({StatusKind::kPublicationMatched, InstanceHandle(s.last_subscription_handle),
                   static_cast<int32_t>(s.current_count), s.current_count_change});
}
void on_liveliness_lost(dds_entity_t, const dds_liveliness_lost_status_t s, void* arg) {
  {
    std::lock_guard lock(st(arg)->mu);
    st(arg)->writer.liveliness_lost = s.total_count;
  }
  st(arg)->notify(
      {StatusKind::kLivelinessLost, InstanceHandle{}, static_cast<int32_t>(s.total_count), s.total_count_change});
}
void on_offered_deadline_missed(dds_entity_t, const dds_offered_deadline_missed_status_t s, void* arg) {
  {
    std::lock_guard lock(st(arg)->mu);
    st(arg)->writer.deadline_missed = s.total_count;
  }
  st(arg)->notify({StatusKind::kDeadlineMissed, InstanceHandle(s.last_instance_handle),
                   static_cast<int32_t>(s.total_count), s.total_count_change});
}
void on_subscription_matched(dds_entity_t, const dds_subscription_matched_status_t s, void* arg) {
  {
    std::lock_guard lock(st(arg)->mu);
    st(arg)->reader.matched_writers = static_cast<int32_t>(s.current_count);
    st(arg)->reader.matched_total = s.total_count;
  }
  st(arg)->notify({StatusKind::kSubscriptionMatched, InstanceHandle(s.last_publication_handle),
                   static_cast<int32_t>(s.current_count), s.current_count_change});
}
void on_liveliness_changed(dds_entity_t, const dds_liveliness_changed_status_t s, void* arg) {
  {
    std::lock_guard lock(st(arg)->mu);
    st(arg)->reader.alive_writers = static_cast<int32_t>(s.alive_count);
    st(arg)->reader.not_alive_writers = static_cast<int32_t>(s.not_alive_count);
    ++st(arg)->reader.liveliness_changes;
  }
  st(arg)->notify({StatusKind::kLivelinessChanged, InstanceHandle(s.last_publication_handle),
                   static_cast<int32_t>(s.alive_count), s.alive_count_change});
}
void on_requested_deadline_missed(dds_entity_t, const dds_requested_deadline_missed_status_t s, void* arg) {
  {
    std::lock_guard lock(st(arg)->mu);
    st(arg)->reader.deadline_missed = s.total_count;
  }
  st(arg)->notify({StatusKind::kDeadlineMissed, InstanceHandle(s.last_instance_handle),
                   static_cast<int32_t>(s.total_count), s.total_count_change});
}
void on_sample_lost(dds_entity_t, const dds_sample_lost_status_t s, void* arg) {
  {
    std::lock_guard lock(st(arg)->mu);
    st(arg)->reader.samples_lost = s.total_count;
  }
  st(arg)->notify(
      {StatusKind::kSampleLost, InstanceHandle{}, static_cast<int32_t>(s.total_count), s.total_count_change});
}

struct ListenerDeleter {
  void operator()(dds_listener_t* l) const { dds_delete_listener(l); }
};
using ListenerPtr = std::unique_ptr<dds_listener_t, ListenerDeleter>;
}  // namespace

dds_listener_t* make_writer_listener(EndpointState* state) {
  dds_listener_t* l = dds_create_listener(state);
  if (!l) throw std::bad_alloc();
  dds_lset_publication_matched(l, on_publication_matched);
  dds_lset_liveliness_lost(l, on_liveliness_lost);
  dds_lset_offered_deadline_missed(l, on_offered_deadline_missed);
  return l;
}

dds_listener_t* make_reader_listener(EndpointState* state) {
  dds_listener_t* l = dds_create_listener(state);
  if (!l) throw std::bad_alloc();
  dds_lset_subscription_matched(l, on_subscription_matched);
  dds_lset_liveliness_changed(l, on_liveliness_changed);
  dds_lset_requested_deadline_missed(l, on_requested_deadline_missed);
  dds_lset_sample_lost(l, on_sample_lost);
  return l;
}

dds_entity_t create_writer(dds_entity_t parent, dds_entity_t topic, const Qos& qos, EndpointState* state) {
  ListenerPtr l(make_writer_listener(state));
  return check(dds_create_writer(parent, topic, qos.get(), l.get()), "dds_create_writer");
}

dds_entity_t create_reader(dds_entity_t parent, dds_entity_t topic, const Qos& qos, EndpointState* state) {
  ListenerPtr l(make_reader_listener(state));
  return check(dds_create_reader(parent, topic, qos.get(), l.get()), "dds_create_reader");
}

InstanceHandle instance_handle_of(dds_entity_t entity) {
  dds_instance_handle_t h = 0;
  check(dds_get_instance_handle(entity, &h), "dds_get_instance_handle");
  return InstanceHandle(h);
}

bool wait_matched(const EndpointState& s, bool writer, int n, Duration timeout) {
  std::unique_lock lock(const_cast<EndpointState&>(s).mu);
  return const_cast<EndpointState&>(s).cv.wait_for(
      lock, timeout, [&] { return (writer ? s.writer.matched_readers : s.reader.matched_writers) >= n; });
}

// ---------------------------------------------------------------------------------------
// Serialized samples taken from a reader
// ---------------------------------------------------------------------------------------
std::size_t take_serdata(dds_entity_t reader, bool take, std::vector<ddsi_serdata*>& sds,
                         std::vector<dds_sample_info_t>& infos, const std::string& topic) {
  infos.resize(sds.size());
  const auto max = static_cast<uint32_t>(sds.size());
  const dds_return_t rc = take ? dds_takecdr(reader, sds.data(), max, infos.data(), DDS_ANY_STATE)
                               : dds_readcdr(reader, sds.data(), max, infos.data(), DDS_ANY_STATE);
  if (rc < 0) check(rc, (take ? "dds_takecdr(" : "dds_readcdr(") + topic + ")");
  return static_cast<std::size_t>(rc);
}

SerdataRefs::~SerdataRefs() {
  for (std::size_t i = 0; i < n; ++i) ddsi_serdata_unref(sds[i]);
}

// ---------------------------------------------------------------------------------------
// CDR size of a sample (Cyclone's serializer)
// ---------------------------------------------------------------------------------------
struct CdrSizer::Impl {
  const uint32_t* ops = nullptr;
  dds_ostream_t os{};
  std::mutex mu;
};

CdrSizer::CdrSizer(const dds_topic_descriptor_t* desc) : impl_(std::make_unique<Impl>()) {
  impl_->ops = desc->m_ops;
  // The encoding Cyclone uses for the type: XCDR1 unless the type needs XCDR2
  // (appendable/mutable types, as ours are).
  dds_ostream_init(&impl_->os, 0, dds_stream_minimum_xcdr_version(desc->m_ops));
}

CdrSizer::~CdrSizer() {
  dds_ostream_fini(&impl_->os);
}

std::uint32_t CdrSizer::size(const void* sample) {
  std::lock_guard lock(impl_->mu);
  impl_->os.m_index = 0;  // reuse the buffer
  if (dds_stream_write(&impl_->os, static_cast<const char*>(sample), impl_->ops) == nullptr) return 0;
  constexpr std::uint32_t kEncapsulationHeader = 4;
  return impl_->os.m_index + kEncapsulationHeader;
}

}  // namespace detail

// ---------------------------------------------------------------------------------------
// Conditions and waitsets
// ---------------------------------------------------------------------------------------
GuardCondition::GuardCondition()
    : Entity(check(dds_create_guardcondition(DDS_CYCLONEDDS_HANDLE), "dds_create_guardcondition")) {}

void GuardCondition::trigger() {
  check(dds_set_guardcondition(handle(), true), "dds_set_guardcondition");
}

void GuardCondition::reset() {
  bool was = false;
  check(dds_take_guardcondition(handle(), &was), "dds_take_guardcondition");
}

bool GuardCondition::triggered() const {
  bool t = false;
  check(dds_read_guardcondition(handle(), &t), "dds_read_guardcondition");
  return t;
}

WaitSet::WaitSet() : Entity(check(dds_create_waitset(DDS_CYCLONEDDS_HANDLE), "dds_create_waitset")) {}

void WaitSet::attach(const Entity& condition, AttachToken token) {
  check(dds_waitset_attach(handle(), condition.handle(), token.value()), "dds_waitset_attach");
}

void WaitSet::detach(const Entity& condition) {
  check(dds_waitset_detach(handle(), condition.handle()), "dds_waitset_detach");
}

std::vector<AttachToken> WaitSet::wait(Duration timeout) {
  const auto n = check(dds_waitset_wait(handle(), buf_.data(), buf_.size(), to_dds(timeout)), "dds_waitset_wait");
  std::vector<AttachToken> out;
  for (std::size_t i = 0; i < std::min<std::size_t>(static_cast<std::size_t>(n), buf_.size()); ++i)
    out.emplace_back(buf_[i]);
  return out;
}

// ---------------------------------------------------------------------------------------
// ShutdownSignal
// ---------------------------------------------------------------------------------------
namespace {
std::atomic<int> g_pipe_write{-1};
std::atomic<ShutdownSignal*> g_instance{nullptr};
struct sigaction g_old_int {};
struct sigaction g_old_term {};
constexpr unsigned char kStopByte = 0;
constexpr unsigned char kRequestByte = 255;

extern "C" void parallax_on_shutdown_signal(int signo) {
  const int saved = errno;
  const int fd = g_pipe_write.load();
  if (fd >= 0) {
    const auto b = static_cast<unsigned char>(signo);
    [[maybe_unused]] const ssize_t r = ::write(fd, &b, 1);
  }
  errno = saved;
}
}  // namespace

ShutdownSignal::ShutdownSignal() {
  ShutdownSignal* expected = nullptr;
  if (!g_instance.compare_exchange_strong(expected, this))
    throw std::logic_error("ShutdownSignal: only one instance per process at a time");
  if (::pipe2(pipe_, O_CLOEXEC) != 0) {
    g_instance = nullptr;
    throw std::runtime_error(std::string("ShutdownSignal: pipe2: ") + std::strerror(errno));
  }
  ::fcntl(pipe_[1], F_SETFL, ::fcntl(pipe_[1], F_GETFL) | O_NONBLOCK);
  g_pipe_write = pipe_[1];
  struct sigaction sa {};
  sa.sa_handler = parallax_on_shutdown_signal;
  sigemptyset(&sa.sa_mask);
  sa.sa_flags = SA_RESTART;
  ::sigaction(SIGINT, &sa, &g_old_int);
  ::sigaction(SIGTERM, &sa, &g_old_term);
  watcher_ = std::thread([this] { watch(); });
}

ShutdownSignal::~ShutdownSignal() {
  ::sigaction(SIGINT, &g_old_int, nullptr);
  ::sigaction(SIGTERM, &g_old_term, nullptr);
  g_pipe_write = -1;
  const unsigned char b = kStopByte;
  [[maybe_unused]] const ssize_t r = ::write(pipe_[1], &b, 1);
  if (watcher_.joinable()) watcher_.join();
  ::close(pipe_[0]);
  ::close(pipe_[1]);
  g_instance = nullptr;
}

void ShutdownSignal::request() {
  const unsigned char b = kRequestByte;
  [[maybe_unused]] const ssize_t r = ::write(pipe_[1], &b, 1);
}

void ShutdownSignal::watch() {
  for (;;) {
    unsigned char b = 0;
    const ssize_t n = ::read(pipe_[0], &b, 1);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0 || b == kStopByte) return;
    if (b != kRequestByte) signo_ = b;
    requested_ = true;
    try {
      guard_.trigger();
    } catch (const std::exception& e) {
      log().error("ShutdownSignal: cannot trigger the guard condition: {}", e.what());
    }
  }
}

}  // namespace parallax::dds
