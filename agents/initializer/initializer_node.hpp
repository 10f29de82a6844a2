#pragma once
/// parallax-initializer's node: owns the DDS entities of the cooperative initializer
/// service, converts messages, and feeds InitializerService.
///
/// Subscribes: robot keyframes (all robots), human keyframes (all humans; transient-local, so
/// a restarted initializer gets the recent human views at once). Publishes: one landmark
/// update per robot keyframe, through a publisher in that robot's partition
/// (dds::robot_partition(id)), keyed by robot id — each robot reads only its own.
/// Malformed samples are rejected with the reason logged and counted; the service goes on.
/// A human whose writer lost liveliness (process gone) is dropped from the history.
/// With an output folder, match.png shows the best-matched robot keyframe that carried its
/// image (coop::draw_match; robots attach it to every keyframe_image_every-th keyframe).
/// matches.csv is streamed and metrics.json rewritten every 2 s, so a killed initializer
/// leaves both whole (docs/run_folder.md).
/// Deterministic mode: a robot keyframe at time t waits (bounded) until every known human has
/// delivered keyframes up to t, so the candidate set — and the result — repeats run to run.
#include <chrono>
#include <filesystem>
#include <map>
#include <memory>
#include <mutex>
#include <set>

#include "parallax/agent/agent_config.hpp"
#include "parallax/agent/initializer_service.hpp"
#include "parallax/agent/metrics.hpp"
#include "parallax/agent/status.hpp"
#include "parallax/base/out_file.hpp"
#include "parallax/dds/entity.hpp"
#include "parallax/dds/wire.hpp"

namespace parallax::initializer {

struct NodeOptions {
  AgentId id = 0;
  std::string name = "initializer";
  int domain = 0;
  agent::InitializerConfig config;  ///< the agent config's `initializer` section and coop options
  bool deterministic = false;
  std::filesystem::path out_dir;  ///< metrics.json, matches.csv, match.png; empty: none
  bool status_stdout = false;
};

class InitializerNode {
 public:
  InitializerNode(NodeOptions options, dds::ShutdownSignal& shutdown);
  ~InitializerNode();
  /// Serves until shutdown is requested; returns the exit code.
  int run();

 private:
  struct Pending {
    RobotKeyframe kf;
    std::chrono::steady_clock::time_point received;
  };
  void take_human_keyframes();
  /// Drops `id`'s history after config.human_grace_s unless it is heard from again first.
  void schedule_drop(AgentId id, const char* why);
  void drop_vanished_humans();
  void refuse_human(AgentId id, KeyframeSeq seq, const std::string& key, const std::string& why);
  void take_robot_keyframes();
  bool ready(const Pending& p) const;
  void serve(Pending& p);
  dds::Writer<parallax_LandmarkUpdate>& update_writer(AgentId robot);
  void write_metrics() const;
  void keep_picture(const RobotKeyframe& kf, const LandmarkUpdate& update, const coop::CoopDiagnostics& diag);

  NodeOptions options_;
  dds::ShutdownSignal& shutdown_;
  InitializerService service_;
  dds::Participant participant_;
  agent::StatusReporter status_;
  dds::Topic<parallax_RobotKeyframe> robot_topic_;
  dds::Topic<parallax_HumanKeyframe> human_topic_;
  dds::Topic<parallax_LandmarkUpdate> update_topic_;
  // Liveliness events arrive on a Cyclone thread; the loop drains them (declared before the
  // reader whose listener fills them).
  std::mutex lost_mu_;
  std::vector<dds::InstanceHandle> lost_writers_;
  std::vector<dds::InstanceHandle> regained_writers_;
  /// Humans whose liveliness was lost: their history is dropped at this time unless they are
  /// heard from again first (config.human_grace_s).
  std::map<AgentId, std::chrono::steady_clock::time_point> drop_at_;
  long long humans_lost_ = 0, humans_back_ = 0, humans_dropped_ = 0;
  std::map<dds::InstanceHandle, AgentId> human_writers_;  ///< publication handle → human id
  dds::Reader<parallax_RobotKeyframe> robot_reader_;
  dds::Reader<parallax_HumanKeyframe> human_reader_;
  struct RobotLink {
    std::unique_ptr<dds::Publisher> publisher;
    std::unique_ptr<dds::Writer<parallax_LandmarkUpdate>> writer;
    std::chrono::steady_clock::time_point writer_created;
    bool warned_unmatched = false;
    std::set<KeyframeSeq> served;  ///< keyframe seqs answered (duplicates are dropped)
    long long keyframes = 0;
  };
  std::map<AgentId, RobotLink> robots_;
  /// The robot's update writer, created (without waiting) when its first keyframe is taken,
  /// so that discovery runs while the keyframe is processed.
  RobotLink& ensure_writer(AgentId robot);
  std::deque<Pending> pending_;
  std::map<std::string, long long> rejected_;  ///< reason (first words) → count
  long long rejected_total_ = 0;
  long long duplicates_ = 0;
  long long features_matched_ = 0;
  std::size_t max_backlog_ = 0;
  std::vector<double> service_ms_;  ///< per robot keyframe: coop processing time
  std::vector<double> wait_ms_;     ///< per robot keyframe: time from receipt to publish
  std::vector<double> selection_ms_, matching_ms_;
  std::chrono::steady_clock::time_point started_ = std::chrono::steady_clock::now();
  OutFile matches_csv_;                  ///< streamed: a keyframe's rows are flushed once it is served
  agent::PeriodicWriter metrics_timer_;  ///< metrics.json rewritten every 2 s (a kill leaves the last)
  /// match.png: the robot keyframe (among those carrying their image) with the most features
  /// initialized so far, drawn against the view that initialized most of them.
  struct Picture {
    int initialized = 0;
    AgentId robot = 0, human = 0;
    KeyframeSeq keyframe = 0, human_seq = 0;
  };
  Picture picture_;
};

}  // namespace parallax::initializer
