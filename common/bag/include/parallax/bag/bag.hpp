#pragma once
/// A recording of DDS samples: an SQLite file in the layout of ROS 2 rosbag2's sqlite3 storage
/// (schema version 3, as written by ROS 2 Humble), plus two tables of Parallax's own:
///
///     schema(schema_version, ros_distro)            one row: 3, "humble"
///     metadata(id, metadata_version, metadata)      empty (rosbag2 keeps metadata.yaml beside)
///     topics(id, name, type, serialization_format, offered_qos_profiles)
///     messages(id, topic_id, timestamp, data)       timestamp: reception, ns since the epoch;
///                                                   data: the sample's CDR with its 4-byte
///                                                   encapsulation header
///     parallax_recording(key, value)                format_version (1), domain, started, ...
///     parallax_samples(message_id, source_timestamp, writer_guid)
///
/// The file is in WAL mode and each sample is committed when written (in batches of at most
/// `flush_every` samples or `flush_period`): a killed recorder leaves a file that opens with
/// every sample committed before it died. Bad files are ConfigError naming the file.
#include <chrono>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <map>
#include <memory>
#include <string>
#include <vector>

struct sqlite3;
struct sqlite3_stmt;

namespace parallax::bag {

/// Closes an SQLite handle (also one whose open failed, which sqlite3_open_v2 still allocates).
struct CloseDb {
  void operator()(sqlite3* db) const;
};
using DbHandle = std::unique_ptr<sqlite3, CloseDb>;

inline constexpr int kRosbagSchemaVersion = 3;
inline constexpr int kFormatVersion = 1;  ///< parallax_recording.format_version this build writes and reads

struct TopicInfo {
  std::int64_t id = 0;
  std::string name;
  std::string type;  ///< e.g. "parallax::RobotKeyframe"
  std::string serialization_format = "cdr";
  std::string offered_qos_profiles;  ///< rosbag2's YAML list of QoS profiles
};

struct Message {
  std::int64_t topic_id = 0;
  std::int64_t timestamp_ns = 0;           ///< reception time
  std::int64_t source_timestamp_ns = 0;    ///< the writer's
  std::vector<unsigned char> writer_guid;  ///< 16 bytes
  std::vector<unsigned char> data;         ///< CDR with encapsulation header
};

class Writer {
 public:
  struct Options {
    int flush_every = 64;
    std::chrono::milliseconds flush_period{200};
  };
  /// Creates the file (an existing file is an error: never overwrite a recording).
  /// `info`: rows of parallax_recording besides format_version.
  Writer(const std::filesystem::path& path, const std::map<std::string, std::string>& info, const Options& options);
  Writer(const std::filesystem::path& path, const std::map<std::string, std::string>& info)
      : Writer(path, info, Options{}) {}
  ~Writer();
  Writer(const Writer&) = delete;
  Writer& operator=(const Writer&) = delete;

  std::int64_t add_topic(const TopicInfo& topic);
  void write(const Message& m);
  /// Commits what is pending.
  void flush();
  std::int64_t messages_written() const { return written_; }
  const std::filesystem::path& path() const { return path_; }

 private:
  void exec(const char* sql);
  void begin_if_needed();
  std::filesystem::path path_;
  Options options_;
  DbHandle db_;
  sqlite3_stmt* insert_message_ = nullptr;
  sqlite3_stmt* insert_sample_ = nullptr;
  bool in_transaction_ = false;
  int pending_ = 0;
  std::chrono::steady_clock::time_point last_commit_;
  std::int64_t written_ = 0;
};

class Reader {
 public:
  /// Opens read-only and checks the layout: a file that is not SQLite, not a recording
  /// (tables missing), or of a newer format_version is a ConfigError naming it.
  explicit Reader(const std::filesystem::path& path);
  ~Reader();
  Reader(const Reader&) = delete;
  Reader& operator=(const Reader&) = delete;

  const std::vector<TopicInfo>& topics() const { return topics_; }
  const std::map<std::string, std::string>& info() const { return info_; }
  std::int64_t message_count() const;
  /// Every message in reception order (timestamp, then id); fn returns false to stop.
  void for_each(const std::function<bool(const Message&)>& fn) const;

 private:
  std::filesystem::path path_;
  DbHandle db_;
  std::vector<TopicInfo> topics_;
  std::map<std::string, std::string> info_;
};

}  // namespace parallax::bag
