#include "parallax/dds/error.hpp"

#include <string>

namespace parallax::dds {

DdsError::DdsError(dds_return_t code, std::string_view what)
    : std::runtime_error(std::string(what) + ": " + dds_strretcode(code)), code_(code) {}

dds_return_t check(dds_return_t rc, std::string_view what) {
  if (rc < 0) throw DdsError(rc, what);
  return rc;
}

}  // namespace parallax::dds
