#pragma once
/// Which Cyclone DDS configuration a Parallax process uses.
///
/// Safe default: when CYCLONEDDS_URI is unset, configure_environment() sets it to
/// file://<source>/deploy/cyclonedds/loopback.xml (interface lo, no multicast, unicast peer
/// 127.0.0.1), so nothing leaves the machine unless the user points CYCLONEDDS_URI at
/// deploy/cyclonedds/lan.xml (or their own file) on purpose.
///
/// Every file the URI names (comma-separated list of `file://path` or plain paths; inline
/// `<CycloneDDS>...` XML fragments are left to Cyclone) must exist and be readable, else a
/// parallax::ConfigError naming the file is thrown (exit 2 in mains). Participant creation
/// failing for a configuration reason is reported the same way (see Participant).
#include <string>
#include <vector>

namespace parallax::dds {

/// Absolute path of deploy/cyclonedds/loopback.xml in this source tree.
std::string default_config_path();

/// Sets CYCLONEDDS_URI to the loopback default when unset, validates the files it names and
/// returns the effective URI. Idempotent; Participant's constructor calls it, so mains need
/// not (but may, to fail early with exit 2). Throws parallax::ConfigError.
std::string configure_environment();

/// The file paths named by a CYCLONEDDS_URI value (inline XML fragments skipped).
std::vector<std::string> config_files_in_uri(const std::string& uri);

}  // namespace parallax::dds
