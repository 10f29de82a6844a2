#include "recording.hpp"

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <memory>
#include <thread>

#include <nlohmann/json.hpp>

#include "parallax/bag/bag.hpp"
#include "parallax/base/errors.hpp"
#include "parallax/base/log.hpp"
#include "parallax/dds/serialized.hpp"
#include "parallax/dds/topics.hpp"

namespace parallax::cli {
namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

/// The QoS of each topic in rosbag2's offered_qos_profiles YAML (history 1 keep-last /
/// 2 keep-all, reliability 1 reliable, durability 1 transient-local / 2 volatile, liveliness
/// 1 automatic), for bag tools; the replayer uses Parallax's own QoS functions.
std::string qos_yaml(const std::string& topic) {
  const bool human = topic == dds::kHumanKeyframeTopic, status = topic == dds::kAgentStatusTopic;
  const bool update = topic == dds::kLandmarkUpdateTopic;
  const int depth = human ? 4 : status ? 1 : update ? 0 : 8;
  return "- history: " + std::string(update ? "2" : "1") + "\n  depth: " + std::to_string(depth) +
         "\n  reliability: 1\n  durability: " + std::string(human || status ? "1" : "2") +
         "\n  liveliness: 1\n  avoid_ros_namespace_conventions: false\n";
}

dds::Qos qos_of(const std::string& topic) {
  if (topic == dds::kRobotKeyframeTopic) return dds::robot_keyframe_qos();
  if (topic == dds::kHumanKeyframeTopic) return dds::human_keyframe_qos();
  if (topic == dds::kLandmarkUpdateTopic) return dds::landmark_update_qos();
  return dds::agent_status_qos();
}

std::vector<std::string> chosen(const std::vector<std::string>& topics) {
  if (topics.empty()) {
    std::vector<std::string> all;
    for (const auto& [name, type] : recordable_topics()) all.push_back(name);
    return all;
  }
  for (const auto& t : topics)
    if (!recordable_topics().count(t)) {
      std::string known;
      for (const auto& [name, type] : recordable_topics()) known += (known.empty() ? "" : ", ") + name;
      throw ConfigError("--topics", "'" + t + "' is not a Parallax topic (" + known + ")");
    }
  return topics;
}

/// One recorded topic: its DDS topic and a serialized reader in the topic's partitions.
struct RecordedTopic {
  std::int64_t bag_id = 0;
  std::string name;
  std::shared_ptr<void> topic;  // the typed dds::Topic<T>
  std::unique_ptr<dds::SerializedReader> reader;
  std::unique_ptr<dds::ReadCondition> condition;
};

template <dds::WireType T>
void open_topic(RecordedTopic& rt, const dds::Participant& p, const dds::Entity& parent) {
  auto topic = std::make_shared<dds::Topic<T>>(p, rt.name);
  rt.reader = std::make_unique<dds::SerializedReader>(parent, *topic, qos_of(rt.name));
  rt.condition = std::make_unique<dds::ReadCondition>(rt.reader->handle());
  rt.topic = topic;
}

std::int64_t now_ns() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::system_clock::now().time_since_epoch())
      .count();
}

}  // namespace

const std::map<std::string, std::string>& recordable_topics() {
  static const std::map<std::string, std::string> topics{
      {dds::kRobotKeyframeTopic, "parallax::RobotKeyframe"},
      {dds::kHumanKeyframeTopic, "parallax::HumanKeyframe"},
      {dds::kLandmarkUpdateTopic, "parallax::LandmarkUpdate"},
      {dds::kAgentStatusTopic, "parallax::AgentStatus"},
  };
  return topics;
}

RecordSummary record(const RecordOptions& o, const std::function<bool()>& stopped) {
  const auto names = chosen(o.topics);
  bag::Writer bag(o.out, {{"domain", std::to_string(o.domain)}, {"started_ns", std::to_string(now_ns())}});
  dds::Participant participant(o.domain);
  dds::Subscriber robots(participant, {"parallax.robot.*"});  // every robot's landmark updates
  std::vector<RecordedTopic> topics;
  dds::WaitSet ws;
  for (const auto& name : names) {
    RecordedTopic rt;
    rt.name = name;
    rt.bag_id = bag.add_topic({0, name, recordable_topics().at(name), "cdr", qos_yaml(name)});
    if (name == dds::kRobotKeyframeTopic) open_topic<parallax_RobotKeyframe>(rt, participant, participant);
    if (name == dds::kHumanKeyframeTopic) open_topic<parallax_HumanKeyframe>(rt, participant, participant);
    if (name == dds::kLandmarkUpdateTopic) open_topic<parallax_LandmarkUpdate>(rt, participant, robots);
    if (name == dds::kAgentStatusTopic) open_topic<parallax_AgentStatus>(rt, participant, participant);
    ws.attach(*rt.condition, dds::AttachToken{static_cast<std::intptr_t>(topics.size())});
    topics.push_back(std::move(rt));
  }
  log().info("recording {} topics on DDS domain {} → {}", topics.size(), o.domain, o.out.string());
  RecordSummary sum;
  const auto t0 = Clock::now();
  auto last_status = t0 - std::chrono::seconds(1);
  std::vector<dds::SerializedSample> buf;
  bag::Message m;
  auto drain = [&] {
    for (auto& rt : topics) {
      buf.clear();
      while (rt.reader->take(buf, 64) > 0) {
      }
      const std::int64_t taken_ns = now_ns();
      for (auto& s : buf) {
        if (!s.info.valid_data) {
          ++sum.instance_changes;
          continue;
        }
        m.topic_id = rt.bag_id;
        m.timestamp_ns = taken_ns;  // Cyclone 0.10 does not expose its reception time
        m.source_timestamp_ns = s.info.source_timestamp;
        m.writer_guid = rt.reader->writer_guid(s.info.publication_handle);
        m.data = std::move(s.data);
        bag.write(m);
        ++sum.samples[rt.name];
        sum.bytes += static_cast<std::int64_t>(m.data.size());
      }
    }
  };
  while (!stopped()) {
    ws.wait(std::chrono::milliseconds(100));
    drain();
    const auto now = Clock::now();
    if (o.duration_s > 0 && now - t0 >= std::chrono::duration<double>(o.duration_s)) break;
    if (now - last_status >= std::chrono::milliseconds(500)) {
      bag.flush();
      last_status = now;
      if (o.status_stdout) {
        nlohmann::json j{
            {"agent", "recorder"}, {"state", "running"}, {"samples", bag.messages_written()}, {"bytes", sum.bytes}};
        std::printf("%s\n", j.dump().c_str());
        std::fflush(stdout);
      }
    }
  }
  drain();
  bag.flush();
  sum.seconds = std::chrono::duration<double>(Clock::now() - t0).count();
  return sum;
}

// ---- replay -------------------------------------------------------------------------------

namespace {

/// A writer per recorded topic (landmark updates: one per robot partition, made on demand).
class ReplayWriters {
 public:
  explicit ReplayWriters(const dds::Participant& p) : p_(p) {}

  /// "" when written, else why the bytes were refused.
  std::string write(const std::string& topic, const std::vector<unsigned char>& data) {
    if (topic == dds::kRobotKeyframeTopic) return dds::write_serialized(robot(), data, scratch_);
    if (topic == dds::kHumanKeyframeTopic) return dds::write_serialized(human(), data, scratch_);
    if (topic == dds::kAgentStatusTopic) return dds::write_serialized(status(), data, scratch_);
    dds::Owned<parallax_LandmarkUpdate> u;
    if (std::string why = dds::decode_serialized(data, u, scratch_); !why.empty()) return why;
    update(u->robot_id).write(*u);
    return {};
  }

  /// Waits until the keyframe writers each have a reader (what a fresh initializer opens).
  bool wait_for_readers(const std::vector<std::string>& topics, std::chrono::duration<double> timeout) {
    const auto end = Clock::now() + timeout;
    for (const auto& t : topics) {
      const auto left = std::chrono::duration_cast<dds::Duration>(end - Clock::now());
      if (t == dds::kRobotKeyframeTopic && !robot().wait_for_readers(1, std::max(left, dds::Duration::zero())))
        return false;
      if (t == dds::kHumanKeyframeTopic && !human().wait_for_readers(1, std::max(left, dds::Duration::zero())))
        return false;
    }
    return true;
  }

  /// Waits (bounded) until every matched reliable reader acknowledged what was written.
  void wait_for_acks(dds::Duration timeout) {
    if (robot_) (void)robot_->wait_for_acks(timeout);
    if (human_) (void)human_->wait_for_acks(timeout);
    if (status_) (void)status_->wait_for_acks(timeout);
    for (auto& [id, w] : updates_) (void)w.writer->wait_for_acks(timeout);
  }

 private:
  template <dds::WireType T>
  struct Typed {
    std::unique_ptr<dds::Topic<T>> topic;
    std::unique_ptr<dds::Writer<T>> writer;
  };
  dds::Writer<parallax_RobotKeyframe>& robot() { return get(robot_t_, robot_, dds::kRobotKeyframeTopic); }
  dds::Writer<parallax_HumanKeyframe>& human() { return get(human_t_, human_, dds::kHumanKeyframeTopic); }
  dds::Writer<parallax_AgentStatus>& status() { return get(status_t_, status_, dds::kAgentStatusTopic); }
  template <dds::WireType T>
  dds::Writer<T>& get(std::unique_ptr<dds::Topic<T>>& t, std::unique_ptr<dds::Writer<T>>& w, const char* name) {
    if (!w) {
      t = std::make_unique<dds::Topic<T>>(p_, name);
      w = std::make_unique<dds::Writer<T>>(p_, *t, qos_of(name));
    }
    return *w;
  }
  struct UpdateWriter {
    std::unique_ptr<dds::Publisher> publisher;
    std::unique_ptr<dds::Writer<parallax_LandmarkUpdate>> writer;
  };
  dds::Writer<parallax_LandmarkUpdate>& update(int robot_id) {
    auto& u = updates_[robot_id];
    if (!u.writer) {
      if (!update_t_) update_t_ = std::make_unique<dds::Topic<parallax_LandmarkUpdate>>(p_, dds::kLandmarkUpdateTopic);
      u.publisher = std::make_unique<dds::Publisher>(p_, std::vector<std::string>{dds::robot_partition(robot_id)});
      u.writer =
          std::make_unique<dds::Writer<parallax_LandmarkUpdate>>(*u.publisher, *update_t_, dds::landmark_update_qos());
    }
    return *u.writer;
  }

  const dds::Participant& p_;
  std::unique_ptr<dds::Topic<parallax_RobotKeyframe>> robot_t_;
  std::unique_ptr<dds::Writer<parallax_RobotKeyframe>> robot_;
  std::unique_ptr<dds::Topic<parallax_HumanKeyframe>> human_t_;
  std::unique_ptr<dds::Writer<parallax_HumanKeyframe>> human_;
  std::unique_ptr<dds::Topic<parallax_AgentStatus>> status_t_;
  std::unique_ptr<dds::Writer<parallax_AgentStatus>> status_;
  std::unique_ptr<dds::Topic<parallax_LandmarkUpdate>> update_t_;
  std::map<int, UpdateWriter> updates_;
  std::vector<unsigned char> scratch_;
};

}  // namespace

ReplaySummary replay(const ReplayOptions& o, const std::function<bool()>& stopped) {
  if (!(o.rate >= 0)) throw ConfigError("--rate", "must be ≥ 0 (0: as fast as possible)");
  const bag::Reader bag(o.file);
  std::map<std::int64_t, std::string> names;  // bag topic id → topic replayed
  std::vector<std::string> replayed;
  for (const auto& t : bag.topics()) {
    if (!recordable_topics().count(t.name)) {
      log().warn("{}: topic '{}' ({}) is not a Parallax topic: not replayed", o.file.string(), t.name, t.type);
      continue;
    }
    if (!o.topics.empty() && std::find(o.topics.begin(), o.topics.end(), t.name) == o.topics.end()) continue;
    names[t.id] = t.name;
    replayed.push_back(t.name);
  }
  (void)chosen(o.topics);  // an unknown --topics name is an error
  dds::Participant participant(o.domain);
  ReplayWriters writers(participant);
  if (!writers.wait_for_readers(replayed, std::chrono::duration<double>(o.wait_for_readers_s)))
    log().warn("replay: no reader for the keyframe topics after {:.0f} s; replaying anyway", o.wait_for_readers_s);
  ReplaySummary sum;
  const auto wall0 = Clock::now();
  std::int64_t t0 = -1;
  bag.for_each([&](const bag::Message& m) {
    if (stopped()) return false;
    const auto it = names.find(m.topic_id);
    if (it == names.end()) {
      ++sum.skipped_topics;
      return true;
    }
    if (t0 < 0) t0 = m.timestamp_ns;
    if (o.rate > 0) {
      const auto due = wall0 + std::chrono::nanoseconds(
                                   static_cast<std::int64_t>(static_cast<double>(m.timestamp_ns - t0) / o.rate));
      while (Clock::now() < due && !stopped())
        std::this_thread::sleep_for(std::min<Clock::duration>(due - Clock::now(), std::chrono::milliseconds(50)));
    }
    if (const std::string why = writers.write(it->second, m.data); why.empty())
      ++sum.samples[it->second];
    else
      ++sum.refused[it->second + ": " + why];
    return true;
  });
  writers.wait_for_acks(std::chrono::seconds(10));
  sum.seconds = std::chrono::duration<double>(Clock::now() - wall0).count();
  // The writers stay for a while: a reader that treats a vanished writer's samples as stale
  // (the initializer drops the keyframes of a robot that is gone) still serves them.
  const auto linger_end =
      Clock::now() + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(o.linger_s));
  while (Clock::now() < linger_end && !stopped()) std::this_thread::sleep_for(std::chrono::milliseconds(50));
  return sum;
}

}  // namespace parallax::cli
