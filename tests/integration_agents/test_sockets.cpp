// The sockets an agent opens with deploy/cyclonedds/loopback.xml, read from /proc: nothing but
// UDP over IPv4, every socket bound to a specific address is on 127.0.0.1, and the only ones
// bound to the wildcard address are Cyclone's two unicast receive sockets (discovery and user
// data) at the ports of the domain and participant index (DDSI port mapping). Cyclone 0.10.2
// has no setting to bind those two to the interface's address (docs/DEVELOPING.md, "Sockets"),
// so this pins what it does: a multicast socket, a TCP listener, IPv6, or any other wildcard
// socket fails the test.
#include <signal.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>
#include <sys/types.h>

#include "process_group.hpp"

namespace parallax {
namespace {
namespace fs = std::filesystem;
using cli::ChildSpec;
using cli::ProcessGroup;

struct Socket {
  std::string table;  ///< udp, udp6, tcp, tcp6, raw, ...
  std::string address;
  unsigned port = 0;
};

std::set<std::string> socket_inodes(pid_t pid) {
  std::set<std::string> out;
  for (const auto& e : fs::directory_iterator(fs::path("/proc") / std::to_string(pid) / "fd")) {
    std::error_code ec;
    const std::string target = fs::read_symlink(e.path(), ec).string();
    if (!ec && target.rfind("socket:[", 0) == 0) out.insert(target.substr(8, target.size() - 9));
  }
  return out;
}

/// The process's sockets found in /proc/net/<table> (its own network namespace's tables).
std::vector<Socket> sockets_of(pid_t pid, std::size_t* unmatched) {
  const auto inodes = socket_inodes(pid);
  std::set<std::string> seen;
  std::vector<Socket> out;
  for (const std::string table : {"udp", "udp6", "tcp", "tcp6", "raw", "raw6", "udplite", "udplite6"}) {
    std::ifstream in(fs::path("/proc") / std::to_string(pid) / "net" / table);
    std::string line;
    std::getline(in, line);  // header
    while (std::getline(in, line)) {
      std::istringstream ls(line);
      std::string sl, local, remote, st, queues, timer, retr, uid, timeout, inode;
      ls >> sl >> local >> remote >> st >> queues >> timer >> retr >> uid >> timeout >> inode;
      if (!inodes.count(inode)) continue;
      seen.insert(inode);
      Socket s{table, local.substr(0, local.find(':')),
               static_cast<unsigned>(std::stoul(local.substr(local.find(':') + 1), nullptr, 16))};
      out.push_back(s);
    }
  }
  *unmatched = inodes.size() - seen.size();  // unix sockets, netlink, ...: not IP
  return out;
}

TEST(Sockets, AgentsListenOnlyWhereLoopbackXmlSays) {
  const fs::path out = fs::path(PARALLAX_TEST_OUTPUT_DIR) / "integration" / "sockets";
  fs::remove_all(out);
  fs::create_directories(out);
  const int domain = 43;  // 40-49: see test_agents_integration.cpp
  const fs::path bin = PARALLAX_BIN_DIR;
  ProcessGroup g;
  g.spawn(ChildSpec{"initializer",
                    {(bin / "parallax-initializer").string(), "--id", "900", "--domain", std::to_string(domain)},
                    (out / "initializer.log").string()});
  g.spawn(ChildSpec{"robot",
                    {(bin / "parallax-robot").string(), "--id", "1", "--scenario",
                     std::string(PARALLAX_SOURCE_DIR) + "/deploy/scenarios/office.pbtxt", "--domain",
                     std::to_string(domain), "--realtime", "--out", (out / "robot").string()},
                    (out / "robot.log").string()});
  std::this_thread::sleep_for(std::chrono::seconds(4));
  std::set<unsigned> allowed;  // DDSI: PB + DG·domain + d1 + PG·index (discovery), d3 (user data)
  for (unsigned index = 0; index < 64; ++index) {
    allowed.insert(7400 + 250 * domain + 10 + 2 * index);
    allowed.insert(7400 + 250 * domain + 11 + 2 * index);
  }
  for (std::size_t i = 0; i < g.size(); ++i) {
    const pid_t pid = g.pid(i);
    ASSERT_GT(pid, 0);
    std::size_t not_ip = 0;
    const auto socks = sockets_of(pid, &not_ip);
    int wildcard = 0, loopback = 0;
    for (const auto& s : socks) {
      const std::string where = s.table + " " + s.address + ":" + std::to_string(s.port);
      EXPECT_EQ(s.table, "udp") << "agent " << i << ": " << where;
      if (s.address == "0100007F") {  // 127.0.0.1, little-endian hex
        ++loopback;
      } else {
        EXPECT_EQ(s.address, "00000000") << "agent " << i << ": bound to a non-loopback address: " << where;
        EXPECT_TRUE(allowed.count(s.port)) << "agent " << i << ": a wildcard socket that is not Cyclone's unicast "
                                           << "receive port: " << where;
        ++wildcard;
      }
    }
    EXPECT_EQ(wildcard, 2) << "agent " << i << ": Cyclone's discovery and data receive sockets";
    EXPECT_GE(loopback, 1) << "agent " << i << ": Cyclone's transmit socket on 127.0.0.1";
    std::cout << "agent " << i << ": " << socks.size() << " IP sockets (" << wildcard << " wildcard, " << loopback
              << " on 127.0.0.1), " << not_ip << " others\n";
  }
  g.terminate_all(std::chrono::seconds(10));
}

}  // namespace
}  // namespace parallax
