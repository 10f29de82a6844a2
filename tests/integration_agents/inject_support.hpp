#pragma once
// Shared by the inject_* test helpers: the wait for the initializer's answer to one keyframe.
#include <chrono>
#include <cstddef>
#include <iostream>
#include <thread>

#include "parallax/dds/convert.hpp"
#include "parallax/dds/entity.hpp"

namespace parallax::test {

/// Waits up to timeout_s for the first valid landmark update: 0 if it answers keyframe `seq`
/// with one match per feature (`features`), 1 otherwise or when none comes.
inline int await_update(dds::Reader<parallax_LandmarkUpdate>& reader, KeyframeSeq seq, std::size_t features,
                        double timeout_s) {
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
  while (std::chrono::steady_clock::now() < deadline) {
    for (auto& s : reader.take()) {
      if (!s.info.valid_data) continue;
      auto u = dds::from_msg(*s.data);
      if (!u.ok()) continue;
      std::cout << "update for keyframe " << u.value().keyframe_seq << " with " << u.value().matches.size()
                << " matches\n";
      if (u.value().keyframe_seq != seq) {
        std::cerr << "an update answered keyframe " << u.value().keyframe_seq << ", not " << seq << "\n";
        return 1;
      }
      return u.value().matches.size() == features ? 0 : 1;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  std::cerr << "no update for the valid keyframe within " << timeout_s << " s\n";
  return 1;
}

}  // namespace parallax::test
