#include "parallax/dataset/frame_source.hpp"

namespace parallax::dataset {

std::optional<Frame> next_readable(FrameSource& source, std::int64_t* skipped,
                                   const std::function<void(const std::string&)>& on_skip) {
  while (true) {
    try {
      return source.next();
    } catch (const UnreadableFrame& e) {
      if (skipped) ++*skipped;
      if (on_skip) on_skip(e.what());
    }
  }
}

}  // namespace parallax::dataset
