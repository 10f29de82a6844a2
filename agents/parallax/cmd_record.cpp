// `parallax record --domain D --out FILE [--topics T,...] [--duration S]` and
// `parallax replay FILE --domain D [--rate R] [--topics T,...]`: recordings of a team's DDS
// traffic (recording.hpp; the file: parallax/bag/bag.hpp, docs/formats.md "Recordings").
#include <cstdio>
#include <iostream>

#include <sys/resource.h>

#include "command.hpp"
#include "recording.hpp"

#include "parallax/base/errors.hpp"
#include "parallax/dds/entity.hpp"

namespace parallax::cli {
namespace {

std::string topic_list() {
  std::string s;
  for (const auto& [name, type] : recordable_topics()) s += (s.empty() ? "" : ", ") + name;
  return s;
}

const CommandRegistrar kRecord{Command{
    "record", "Record every Parallax topic's samples of a DDS domain into an SQLite file (rosbag2 layout)",
    [](CLI::App& sub) -> std::function<int()> {
      auto o = std::make_shared<RecordOptions>();
      sub.add_option("--domain", o->domain, "DDS domain id")->required()->check(CLI::Range(0, 232));
      sub.add_option("--out", o->out, "recording to create (an existing file is refused)")->required();
      sub.add_option("--topics", o->topics, "only these topics (" + topic_list() + ")")->delimiter(',');
      sub.add_option("--duration", o->duration_s, "stop after this many seconds (default: at SIGINT/SIGTERM)")
          ->check(CLI::NonNegativeNumber);
      sub.add_flag("--status-stdout", o->status_stdout, "print a JSON status line every 0.5 s (for the launcher)");
      return [o]() {
        dds::ShutdownSignal shutdown;
        const RecordSummary s = record(*o, [&] { return shutdown.requested(); });
        std::int64_t total = 0;
        for (const auto& [t, n] : s.samples) {
          std::fprintf(stderr, "  %-26s %8lld samples\n", t.c_str(), static_cast<long long>(n));
          total += n;
        }
        rusage ru{};
        ::getrusage(RUSAGE_SELF, &ru);
        const double cpu = static_cast<double>(ru.ru_utime.tv_sec + ru.ru_stime.tv_sec) +
                           1e-6 * static_cast<double>(ru.ru_utime.tv_usec + ru.ru_stime.tv_usec);
        std::fprintf(
            stderr, "recorded %lld samples (%.1f MB of CDR) in %.1f s, CPU %.2f s (%.0f %% of one core) → %s%s\n",
            static_cast<long long>(total), static_cast<double>(s.bytes) / 1e6, s.seconds, cpu,
            s.seconds > 0 ? 100.0 * cpu / s.seconds : 0.0, o->out.string().c_str(),
            s.instance_changes > 0
                ? (" (" + std::to_string(s.instance_changes) + " disposes/unregisters seen, not stored)").c_str()
                : "");
        return kExitOk;
      };
    }}};

const CommandRegistrar kReplay{Command{
    "replay", "Republish a recording's samples on a DDS domain with their original timing (or faster)",
    [](CLI::App& sub) -> std::function<int()> {
      auto o = std::make_shared<ReplayOptions>();
      sub.add_option("FILE", o->file, "recording written by `parallax record`")->required();
      sub.add_option("--domain", o->domain, "DDS domain id")->required()->check(CLI::Range(0, 232));
      sub.add_option("--rate", o->rate, "speed factor of the original timing; 0: as fast as possible")
          ->capture_default_str();
      sub.add_option("--topics", o->topics, "only these topics (" + topic_list() + ")")->delimiter(',');
      sub.add_option("--wait-for-readers", o->wait_for_readers_s,
                     "wait at most this long for a reader of the keyframe topics before the first sample [s]")
          ->capture_default_str()
          ->check(CLI::NonNegativeNumber);
      sub.add_option("--linger", o->linger_s,
                     "keep the writers this long after the last sample [s] (readers drop a vanished writer's samples)")
          ->capture_default_str()
          ->check(CLI::NonNegativeNumber);
      return [o]() {
        dds::ShutdownSignal shutdown;
        const ReplaySummary s = replay(*o, [&] { return shutdown.requested(); });
        std::int64_t total = 0, refused = 0;
        for (const auto& [t, n] : s.samples) {
          std::fprintf(stderr, "  %-26s %8lld samples\n", t.c_str(), static_cast<long long>(n));
          total += n;
        }
        for (const auto& [why, n] : s.refused) {
          std::fprintf(stderr, "  refused %lld: %s\n", static_cast<long long>(n), why.c_str());
          refused += n;
        }
        std::fprintf(stderr, "replayed %lld samples in %.1f s%s\n", static_cast<long long>(total), s.seconds,
                     refused > 0 ? (", " + std::to_string(refused) + " refused").c_str() : "");
        return refused > 0 ? kExitFailure : kExitOk;
      };
    }}};

}  // namespace
}  // namespace parallax::cli
