#pragma once
/// `parallax record` and `parallax replay`: the DDS side of recordings (parallax::bag holds the
/// file). The recorder is a read-only participant with one reader per Parallax topic (landmark
/// updates in every robot's partition, parallax.robot.*), each with the QoS the agents' own
/// readers use, storing every sample as it arrived; the replayer republishes a recording's
/// samples with their original spacing (or faster), each through a writer of its topic with
/// the agents' QoS, landmark updates in the partition of the robot they address.
#include <chrono>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <map>
#include <string>
#include <vector>

namespace parallax::cli {

/// The topics a recording can hold (name → IDL type name).
const std::map<std::string, std::string>& recordable_topics();

struct RecordOptions {
  int domain = 0;
  std::filesystem::path out;
  std::vector<std::string> topics;  ///< empty: every recordable topic
  double duration_s = 0;            ///< 0: until SIGINT/SIGTERM
  bool status_stdout = false;       ///< one JSON status line per 0.5 s (for the launcher)
};

struct RecordSummary {
  std::map<std::string, std::int64_t> samples;  ///< per topic
  std::int64_t instance_changes = 0;            ///< disposes / unregisters seen (not stored)
  std::int64_t bytes = 0;
  double seconds = 0;
};
// messages.timestamp is the recorder's system clock when it took the sample from its reader
// (it waits on every reader, so within about a millisecond of its arrival): Cyclone 0.10
// does not expose its reception time. The writer's source timestamp is kept beside it.

/// Records until `stop` becomes true (a signal) or the duration has passed.
RecordSummary record(const RecordOptions& options, const std::function<bool()>& stopped);

struct ReplayOptions {
  std::filesystem::path file;
  int domain = 0;
  double rate = 1.0;                ///< 0: as fast as the readers take them
  std::vector<std::string> topics;  ///< empty: every topic of the recording
  double wait_for_readers_s = 10;   ///< before the first sample, at most this for readers
  double linger_s = 3;              ///< keep the writers this long after the last sample (a signal ends it)
};

struct ReplaySummary {
  std::map<std::string, std::int64_t> samples;  ///< written per topic
  std::map<std::string, std::int64_t> refused;  ///< per reason (bytes not a sample)
  std::int64_t skipped_topics = 0;              ///< samples of topics not replayed
  double seconds = 0;
};

ReplaySummary replay(const ReplayOptions& options, const std::function<bool()>& stopped);

}  // namespace parallax::cli
